"""Solver backends behind one small interface, looked up by name in `BACKENDS`.

A `Backend` builds a mission's `ConeProgram` and solves any `ConeProgram`
into a `ConeSolution`. The registry is a plain dict, as qpsolvers keeps its
solvers: ``BACKENDS[settings.backend]`` is the one place the backend's name
is read.

- "clarabel": the lossless-convex minimum-fuel SOCP (`build_program`),
  solved by Clarabel's interior-point method (the reference).
- "qoco": the same SOCP solved by QOCO (`qoco_`), Clarabel answering
  whenever QOCO cannot (QOCO proves no infeasibility); the tf searches
  probe with the reference instead (`Backend.certifies`).
- "qpsolvers": the minimum-energy QP with a polyhedral inner thrust set
  (`build_qp_program`), solved by any QP solver qpsolvers has.

The SOCP backends (``reuses``) solve programs from the planner's cache of
structures (`offboard.planning.solve.parametric`) and keep their solver objects
in its workspaces (the ``slots`` argument of ``solve``), so a solve of an
already seen mission shape is a data update, not a new setup.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.backends.clarabel_ import ClarabelSettings, solve_clarabel
from offboard.planning.backends.qoco_ import QocoSettings, solve_qoco
from offboard.planning.backends.qpsolvers_ import available_solvers, solve_qpsolvers
from offboard.planning.formulation import build_program
from offboard.planning.polyhedral import build_qp_program
from offboard.planning.program import ConeProgram
from offboard.planning.solution import ConeSolution


class BackendOptions(Protocol):
    """What a backend reads from the planner's settings (`PlannerSettings`)."""

    @property
    def clarabel(self) -> ClarabelSettings:
        """Clarabel settings for the SOCP."""
        ...

    @property
    def qoco(self) -> QocoSettings:
        """QOCO settings for the SOCP."""
        ...

    @property
    def qp_solver(self) -> str:
        """The QP solver, by its qpsolvers name."""
        ...

    @property
    def azimuth_facets(self) -> int:
        """Azimuth facets of the polyhedral thrust set."""
        ...

    @property
    def elevation_facets(self) -> int:
        """Elevation facets of the polyhedral thrust set."""
        ...

    @property
    def qp_options(self) -> tuple[tuple[str, float | bool], ...]:
        """Extra keyword settings of the QP solver, as (name, value) pairs."""
        ...


@dataclass(frozen=True)
class Backend:
    """One way to turn a mission into a solved program.

    Attributes:
        name: the key of the backend in `BACKENDS` (``settings.backend``).
        socp: it solves the lossless-convex SOCP itself: ``z`` holds the
            slack sigma and an infeasible solve proves the mission
            infeasible. False for an inner approximation (the QP): ``z =
            [r, u]``, sigma is ``|u|``, and infeasibility proves nothing.
        build: ``(mission, options, excluded groups) -> program``.
        solve: ``(program, options, warm start z or None[, slots]) ->
            solution``; infeasibility is a status, other failures raise
            `SolverFailed`. ``slots`` (a dict, optional) is where the
            backend may keep its solver for the next program of the same
            sparsity.
        label: ``options -> name`` reported in `SolveStats.backend`.
        check: raises ValueError when ``options`` cannot run on this machine.
        reuses: its programs are `build_program`'s, so they may come from
            the cache of structures (`parametric.PROGRAMS`) and ``slots``.
        certifies: its infeasible status is cheap and a proof: the tf
            searches may probe with it (else they probe with `REFERENCE`).
        condenses: its solves may go through a condensed program
            (`planning.solve.condensing`, when that is smaller). Not QOCO: on
            condensed programs it stopped with numerical errors and once
            reported solved with a residual of 2.4 after 6 iterations.
    """

    name: str
    socp: bool
    build: Callable[[Mission, BackendOptions, frozenset[str]], ConeProgram]
    solve: Callable[..., ConeSolution]
    label: Callable[[BackendOptions], str]
    check: Callable[[BackendOptions], None]
    reuses: bool = False
    certifies: bool = True
    condenses: bool = False


def _build_socp(m: Mission, s: BackendOptions, exclude: frozenset[str]) -> ConeProgram:
    """The minimum-fuel SOCP of ``m`` without the groups in ``exclude``."""
    return build_program(m, exclude)


def _solve_socp(
    p: ConeProgram,
    s: BackendOptions,
    warm_start: np.ndarray | None,
    slots: dict | None = None,
) -> ConeSolution:
    """Solve with Clarabel; an interior-point method takes no warm start."""
    return solve_clarabel(p, s.clarabel, slots)


def _solve_qoco(
    p: ConeProgram,
    s: BackendOptions,
    warm_start: np.ndarray | None,
    slots: dict | None = None,
) -> ConeSolution:
    """Solve with QOCO (Clarabel when QOCO has no answer); no warm start."""
    return solve_qoco(p, s.qoco, s.clarabel, slots)


def _build_qp(m: Mission, s: BackendOptions, exclude: frozenset[str]) -> ConeProgram:
    """The minimum-energy QP of ``m`` with the settings' thrust facets."""
    return build_qp_program(m, s.azimuth_facets, s.elevation_facets, tuple(exclude))


def _solve_qp(
    p: ConeProgram,
    s: BackendOptions,
    warm_start: np.ndarray | None,
    slots: dict | None = None,
) -> ConeSolution:
    """Solve with the settings' QP solver, ``warm_start`` as its initial guess."""
    return solve_qpsolvers(p, s.qp_solver, warm_start, dict(s.qp_options))


def _check_qp(s: BackendOptions) -> None:
    """Raise ValueError when the QP solver is not installed."""
    if s.qp_solver not in available_solvers():
        raise ValueError(
            f"qp_solver = {s.qp_solver!r}: expected an installed QP solver, "
            f"one of {', '.join(available_solvers())}"
        )


def _check_nothing(s: BackendOptions) -> None:
    """Clarabel and QOCO are dependencies: always there."""


BACKENDS: dict[str, Backend] = {
    "clarabel": Backend(
        name="clarabel",
        socp=True,
        build=_build_socp,
        solve=_solve_socp,
        label=lambda s: "clarabel",
        check=_check_nothing,
        reuses=True,
        condenses=True,
    ),
    "qoco": Backend(
        name="qoco",
        socp=True,
        build=_build_socp,
        solve=_solve_qoco,
        label=lambda s: "qoco",
        check=_check_nothing,
        reuses=True,
        certifies=False,
    ),
    "qpsolvers": Backend(
        name="qpsolvers",
        socp=False,
        build=_build_qp,
        solve=_solve_qp,
        label=lambda s: f"qpsolvers:{s.qp_solver}",
        check=_check_qp,
    ),
}
"""Every backend by name; ``PlannerSettings.backend`` is one of the keys."""

REFERENCE = "clarabel"
"""The backend that proves feasibility (the SOCP): diagnoses and SCP use it."""

__all__ = [
    "BACKENDS",
    "REFERENCE",
    "Backend",
    "BackendOptions",
    "ClarabelSettings",
    "QocoSettings",
]
