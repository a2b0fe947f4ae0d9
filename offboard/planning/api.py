"""`plan(mission) -> Plan`: formulate, solve, check, and search tf.

Backends: "clarabel" solves the lossless-convex SOCP (the reference);
"qpsolvers" solves the minimum-energy QP with a polyhedral inner thrust set
(`polyhedral.py`) through any QP solver qpsolvers has. Feasibility is
always proven with the SOCP: an infeasible mission raises
`InfeasibleMission` with a `Diagnosis`, never a garbage plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from offboard.mission.model import Mission, TimeMode
from offboard.planning import checks, min_time
from offboard.planning.backends.clarabel_ import ClarabelSettings, solve_clarabel
from offboard.planning.backends.qpsolvers_ import available_solvers, solve_qpsolvers
from offboard.planning.diagnosis import Diagnosis, diagnose, static_conflicts
from offboard.planning.errors import InfeasibleMission, PlanningError
from offboard.planning.formulation import (
    Layout,
    build_program,
    velocities_from_positions,
)
from offboard.planning.plan import Plan, SolveStats
from offboard.planning.polyhedral import build_qp_program
from offboard.planning.solution import ConeSolution

BACKENDS = ("clarabel", "qpsolvers")


@dataclass(frozen=True)
class PlannerSettings:
    """How to plan; never part of the mission.

    Attributes:
        backend: "clarabel" (SOCP, minimum fuel) or "qpsolvers" (QP,
            minimum energy, polyhedral thrust set).
        clarabel: Clarabel settings for the SOCP.
        qp_solver: qpsolvers' name of the QP solver.
        azimuth_facets, elevation_facets: size of the polyhedral thrust set.
        tf_tolerance: relative tolerance of the tf searches.
        qp_options: extra keyword settings for the QP solver, as (name,
            value) pairs (e.g. OSQP's ``eps_abs``, ``polish``, ``time_limit``).
    """

    backend: str = "clarabel"
    clarabel: ClarabelSettings = field(default_factory=ClarabelSettings)
    qp_solver: str = "clarabel"
    azimuth_facets: int = 8
    elevation_facets: int = 4
    tf_tolerance: float = 0.01
    qp_options: tuple[tuple[str, float | bool], ...] = ()

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(
                f"backend = {self.backend!r}: expected one of {', '.join(BACKENDS)}"
            )
        if self.backend == "qpsolvers" and self.qp_solver not in available_solvers():
            raise ValueError(
                f"qp_solver = {self.qp_solver!r}: expected an installed QP solver, "
                f"one of {', '.join(available_solvers())}"
            )
        if not 0 < self.tf_tolerance < 1:
            raise ValueError(
                f"tf_tolerance = {self.tf_tolerance}: expected 0 < tolerance < 1"
            )


@dataclass(frozen=True)
class _Solved:
    """One feasible solve at one tf."""

    mission: Mission
    solution: ConeSolution
    build_s: float


def _solve(
    m: Mission, s: PlannerSettings, exclude=frozenset(), warm_start=None
) -> _Solved | None:
    """Formulate and solve ``m`` once; None when infeasible.

    ``warm_start`` (a z of the QP's layout) is passed to the QP solver as
    its initial guess; Clarabel (interior point) takes none.
    """
    t0 = time.perf_counter()
    if s.backend == "clarabel":
        program = build_program(m, exclude)
        build_s = time.perf_counter() - t0
        solution = solve_clarabel(program, s.clarabel)
    else:
        program = build_qp_program(
            m, s.azimuth_facets, s.elevation_facets, tuple(exclude)
        )
        build_s = time.perf_counter() - t0
        solution = solve_qpsolvers(program, s.qp_solver, warm_start, dict(s.qp_options))
    return _Solved(m, solution, build_s) if solution.status.feasible else None


def _fuel(found: _Solved) -> float:
    """Dt * sum ||u_k|| of a solve (the SOCP's objective at its optimum)."""
    m = found.mission
    _, u, _ = Layout(m.steps, with_sigma=False).split(found.solution.z)
    return float(m.dt * np.sum(np.linalg.norm(u, axis=1)))


def _socp_feasible(s: PlannerSettings):
    reference = PlannerSettings(clarabel=s.clarabel, tf_tolerance=s.tf_tolerance)

    def feasible(m: Mission, exclude: frozenset[str] = frozenset()) -> bool:
        return _solve(m, reference, exclude) is not None

    def tf_min(m: Mission) -> float | None:
        found = min_time.min_time(m, lambda mm: _solve(mm, reference), s.tf_tolerance)
        return None if found is None else found.tf

    return feasible, tf_min


def diagnose_mission(m: Mission, s: PlannerSettings = PlannerSettings()) -> Diagnosis:
    """The diagnosis of a mission that failed to plan with ``s``."""
    feasible, tf_min = _socp_feasible(s)
    if static_conflicts(m):
        return diagnose(m, feasible, tf_min)
    if s.backend != "clarabel" and feasible(m):
        return Diagnosis(
            ("thrust_facets",),
            f"mission '{m.name}' is feasible as a cone program but not with the "
            f"polyhedral thrust set ({s.azimuth_facets} x {s.elevation_facets} "
            "facets); use more facets or the clarabel backend.",
        )
    if m.time_mode is not TimeMode.FIXED:
        found = tf_min(m)
        if found is None:  # infeasible at every tf: explain it at the reference tf
            d = diagnose(m, feasible, lambda _: None)
            return Diagnosis(d.blocks, d.message, None, d.solves)
        m = m.with_tf(found)
    return diagnose(m, feasible, tf_min)


def _to_plan(found: _Solved, s: PlannerSettings, solves: int, t0: float) -> Plan:
    m, sol = found.mission, found.solution
    r, u, sigma = Layout(m.steps, with_sigma=s.backend == "clarabel").split(sol.z)
    if s.backend != "clarabel":
        sigma = np.linalg.norm(u, axis=1)  # the QP has no slack: sigma = |u|
    v = velocities_from_positions(m, r, u)
    t = np.linspace(0.0, m.tf, m.steps + 1)
    backend = "clarabel" if s.backend == "clarabel" else f"qpsolvers:{s.qp_solver}"
    return Plan(
        t=t,
        position=r.copy(),
        velocity=v,
        accel=u.copy(),
        sigma=sigma.copy(),
        fuel=float(m.dt * np.sum(sigma)),
        tf=m.tf,
        status=sol.status.value,
        lossless_gap=checks.lossless_gap(u, sigma),
        intersample=checks.intersample_check(m, t, r, v, u),
        stats=SolveStats(
            backend=backend,
            solver_status=sol.solver_status,
            build_s=found.build_s,
            solve_s=sol.solve_s,
            iterations=sol.iterations,
            solves=solves,
            total_s=time.perf_counter() - t0,
        ),
        gravity=m.gravity.copy(),
        mission=m.name,
    )


def _diagnosis(m: Mission, s: PlannerSettings, diagnose: bool) -> Diagnosis:
    if diagnose:
        return diagnose_mission(m, s)
    return Diagnosis((), f"mission '{m.name}' is infeasible (not diagnosed)")


def plan(
    mission: Mission,
    settings: PlannerSettings = PlannerSettings(),
    warm_start: np.ndarray | None = None,
    diagnose: bool = True,
) -> Plan:
    """Plan ``mission``: minimum fuel at its tf, or after the tf search it asks for.

    Args:
        mission: the problem.
        settings: backend and solver settings.
        warm_start: initial guess z for the QP backend (fixed tf only), in
            the QP's layout (`Layout` without sigma: positions, then u).
        diagnose: find out why an infeasible mission is infeasible (extra
            solves); False raises at once with an undiagnosed `Diagnosis`
            (in-flight replanning cannot wait for a diagnosis).

    Raises:
        InfeasibleMission: no plan exists; ``.diagnosis`` says why.
        SolverFailed: the solver stopped without an answer.
    """
    t0 = time.perf_counter()
    if mission.obstacles:  # keep-outs are non-convex: sequential convex programming
        from offboard.planning.nonconvex import scp

        return scp.plan(mission, settings)
    if static_conflicts(mission):  # provable without a solver, at any tf
        raise InfeasibleMission(_diagnosis(mission, settings, diagnose))
    probe = lambda m: _solve(m, settings)  # noqa: E731
    if mission.time_mode is TimeMode.FIXED:
        found, solves = _solve(mission, settings, warm_start=warm_start), 1
    elif mission.time_mode is TimeMode.MIN_TIME:
        result = min_time.min_time(mission, probe, settings.tf_tolerance)
        found, solves = (result.result, result.solves) if result else (None, 0)
    else:
        result = min_time.min_fuel(mission, probe, _fuel, settings.tf_tolerance)
        found, solves = (result.result, result.solves) if result else (None, 0)
    if found is None:
        raise InfeasibleMission(_diagnosis(mission, settings, diagnose))
    if not isinstance(found, _Solved):
        raise PlanningError(f"internal: probe returned {type(found).__name__}")
    return _to_plan(found, settings, solves, t0)
