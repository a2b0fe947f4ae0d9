"""Solver trouble: one retry on rescaled data, then a clear numerical-trouble error.

A solver that stops without an answer (Clarabel's ``InsufficientProgress``,
``NumericalError``, ``MaxIterations``, ...) is retried once on the same
program in unit-order variables: positions in units of the mission's
largest length ``L`` (m), accelerations and the thrust slack in units of
``rho2`` (m/s^2), every constraint row divided by its largest coefficient
(a second-order cone by its cone's largest, so the cone is kept) and the
cost by its largest entry. The rescaled program has the same solutions,
``z = D z'``. If the retry fails too, `NumericalTrouble` (a `SolverFailed`:
the CLI's exit 3) names the solver's statuses and the mission's
conditioning, i.e. the ranges of its data, instead of a bare status.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from offboard.mission.model import Mission
from offboard.planning.errors import PlanningError, SolverFailed
from offboard.planning.formulation import Layout
from offboard.planning.program import Cone, ConeProgram
from offboard.planning.solution import ConeSolution


@dataclass(frozen=True)
class Conditioning:
    """The ranges of a program's data and the mission's scales behind them.

    Attributes:
        a_min, a_max: smallest and largest |nonzero| of ``A``.
        b_max: largest |b|.
        length_m: the mission's largest length (positions, bounds), m.
        dt_s: the time step, s.
        rho1, rho2: thrust per mass bounds, m/s^2.
    """

    a_min: float
    a_max: float
    b_max: float
    length_m: float
    dt_s: float
    rho1: float
    rho2: float

    def describe(self) -> str:
        """One sentence with the ranges, for an error message."""
        return (
            f"constraint coefficients span {self.a_min:.1e} .. {self.a_max:.1e} "
            f"(ratio {self.a_max / self.a_min:.1e}), right-hand sides up to "
            f"{self.b_max:.1e}; lengths up to {self.length_m:.3g} m, "
            f"dt = {self.dt_s:.3g} s, thrust/mass {self.rho1:.3g} .. "
            f"{self.rho2:.3g} m/s^2"
        )


def mission_length(m: Mission) -> float:
    """The largest finite length of ``m`` (positions, bounds), m; at least 1."""
    parts = [m.start_position, m.final_position, m.room_lower, m.room_upper]
    parts += [w.position for w in m.waypoints]
    parts += [c.lower for c in m.corridors] + [c.upper for c in m.corridors]
    values = np.abs(np.concatenate(parts))
    values = values[np.isfinite(values)]
    return float(max(1.0, values.max(initial=0.0)))


def conditioning(m: Mission, p: ConeProgram) -> Conditioning:
    """The data ranges of ``p``, the program of ``m``."""
    a = np.abs(p.A.data[p.A.data != 0])
    return Conditioning(
        a_min=float(a.min(initial=np.inf)) if a.size else 0.0,
        a_max=float(a.max(initial=0.0)),
        b_max=float(np.abs(p.b).max(initial=0.0)),
        length_m=mission_length(m),
        dt_s=m.dt,
        rho1=m.vehicle.rho1,
        rho2=m.vehicle.rho2,
    )


class NumericalTrouble(SolverFailed):
    """The solver failed on the program and on its rescaled copy.

    ``statuses`` are the solver's words (as given, rescaled);
    ``conditioning`` the data ranges of the mission's program.
    """

    def __init__(
        self,
        mission: str,
        backend: str,
        statuses: tuple[str, str],
        conditioning: Conditioning,
        program: ConeProgram | None = None,
    ):
        super().__init__(backend, statuses[-1], program)
        self.statuses = statuses
        self.conditioning = conditioning
        message = (
            f"numerical trouble planning mission '{mission}': {backend} stopped "
            f"with status {statuses[0]!r}, and with {statuses[1]!r} on the data "
            f"rescaled to unit order. The conditioning of its data: "
            f"{conditioning.describe()}. Ranges beyond about 1e6 stall "
            "interior-point solvers: check the units (m, s, kg, N)."
        )
        PlanningError.__init__(self, message)


def column_scales(m: Mission, lay: Layout, n: int) -> np.ndarray:
    """Unit-order variable scales D (``z = D z'``): L for positions, rho2 after."""
    d = np.full(n, max(m.vehicle.rho2, 1e-12))
    d[: lay.u0] = mission_length(m)
    return d


def rescaled(p: ConeProgram, d: np.ndarray) -> tuple[ConeProgram, np.ndarray, float]:
    """``p`` in variables ``z' = z / d``, rows and cost normalised.

    Returns (the program, the row scales E, the cost scale c): its optimum
    is ``z = d z'``, its duals ``y = E y' / c``.
    """
    A = p.A @ sp.diags(d)
    row_max = np.zeros(p.shape[0])
    np.maximum.at(row_max, A.indices, np.abs(A.data))
    for span in p.spans:  # a cone's rows share one scale
        if span.cone is Cone.SOC:
            rows = row_max[span.start : span.stop].reshape(-1, span.soc_dim)
            rows[:] = rows.max(axis=1, keepdims=True)
    e = 1.0 / np.where(row_max > 0, row_max, 1.0)
    q = p.q * d
    c = 1.0 / max(float(np.abs(q).max(initial=0.0)), 1e-300)
    P = None if p.P is None else (sp.diags(d) @ p.P @ sp.diags(d) * c).tocsc()
    out = ConeProgram(
        P=P,
        q=q * c,
        A=(sp.diags(e) @ A).tocsc(),
        b=p.b * e,
        n_zero=p.n_zero,
        n_nonneg=p.n_nonneg,
        soc_dims=p.soc_dims,
        spans=p.spans,
    )
    return out, e, c


def solve_or_rescale(
    m: Mission,
    p: ConeProgram,
    solve: Callable[[ConeProgram, bool], ConeSolution],
    backend: str,
    with_sigma: bool = True,
) -> ConeSolution:
    """``solve(p, reuse=True)``; on `SolverFailed` once more rescaled, then raise.

    ``solve(program, reuse)``: the backend's solve; the rescaled program is
    solved with ``reuse=False`` (its own sparsity-preserving copy, but data
    the kept solver should not take).

    Raises:
        NumericalTrouble: both solves failed.
    """
    try:
        return solve(p, True)
    except NumericalTrouble:
        raise
    except SolverFailed as first:
        lay = Layout(m.steps, with_sigma=with_sigma)
        d = column_scales(m, lay, p.shape[1])
        scaled, e, c = rescaled(p, d)
        try:
            sol = solve(scaled, False)
        except SolverFailed as second:
            raise NumericalTrouble(
                m.name, backend, (first.status, second.status),
                conditioning(m, p), p,
            ) from second  # fmt: skip
        dual = sol.dual * e / c if sol.dual.size == e.size else sol.dual
        return ConeSolution(
            status=sol.status,
            solver_status=f"{first.status} -> rescaled: {sol.solver_status}",
            z=sol.z * d,
            dual=dual,
            objective=sol.objective / c,
            iterations=sol.iterations,
            solve_s=sol.solve_s,
        )
