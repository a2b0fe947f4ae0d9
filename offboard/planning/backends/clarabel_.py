"""Solve a `ConeProgram` with Clarabel's interior-point method.

`solve_clarabel` sets a solver up from scratch; given a ``slots`` dict (a
`parametric.Workspace`'s ``solvers``) it keeps the ``DefaultSolver`` there
and later solves of the same sparsity go through ``solver.update(q=, b=,
A=data)``, which skips the allocation and the KKT's symbolic analysis
(presolve is off, so updates are always allowed). A failed solve drops the
kept solver. Only the entries that changed since the kept solver's last
solve are sent (partial updates). Clarabel takes no warm start: the
iterations are unchanged.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

from offboard.planning.errors import SolverFailed
from offboard.planning.program import ConeProgram
from offboard.planning.solution import ConeSolution, SolveStatus

_STATUS = {
    "Solved": SolveStatus.OPTIMAL,
    "AlmostSolved": SolveStatus.OPTIMAL_INACCURATE,
    "PrimalInfeasible": SolveStatus.INFEASIBLE,
    "AlmostPrimalInfeasible": SolveStatus.INFEASIBLE,
}


@dataclass(frozen=True)
class ClarabelSettings:
    """The Clarabel settings the planner changes from Clarabel's defaults.

    Iterative refinement off halves the solve time on this problem with
    the same iterations and objective to ~1e-9 (``shared/notes/solvers.md``
    and ``tools/bench_planner.py``). ``tol`` is the feasibility tolerance
    (residuals), ``tol_gap`` the duality gap's (absolute and relative): a
    gap of 1e-7 takes one iteration fewer than 1e-8 (486 against 522 over
    38 shipped and generated missions) and moved the fuel by at most 2e-8
    relative, but a random mission of the CVXPY cross-check came out with
    a lossless gap of 1.09e-6 at 1e-7, over the 1e-6 the planner is checked
    to: 1e-8.
    """

    tol: float = 1e-8
    tol_gap: float = 1e-8
    max_iter: int = 100
    iterative_refinement: bool = False
    time_limit_s: float = float("inf")


def _settings(s: ClarabelSettings) -> clarabel.DefaultSettings:
    st = clarabel.DefaultSettings()
    st.verbose = False
    st.max_iter = s.max_iter
    st.time_limit = s.time_limit_s
    st.tol_feas = s.tol
    st.tol_gap_abs = st.tol_gap_rel = s.tol_gap
    st.iterative_refinement_enable = s.iterative_refinement
    st.presolve_enable = False  # there are no infinite rows to drop
    return st


def _cones(p: ConeProgram) -> list:
    cones = []
    if p.n_zero:
        cones.append(clarabel.ZeroConeT(p.n_zero))
    if p.n_nonneg:
        cones.append(clarabel.NonnegativeConeT(p.n_nonneg))
    return cones + [clarabel.SecondOrderConeT(d) for d in p.soc_dims]


@dataclass
class _Kept:
    """A kept solver and the data it holds (copies), to send only what changed."""

    solver: clarabel.DefaultSolver
    q: np.ndarray
    b: np.ndarray
    a_data: np.ndarray

    def update(self, p: ConeProgram) -> None:
        """Give the solver ``p``'s data, only the entries that differ.

        A tf probe changes ``q``, the ``dt`` entries of ``A`` (a fifth of
        them) and a few of ``b``; a replan from a new state a few of ``b``;
        a repeated plan nothing. Clarabel takes partial updates as
        (indices, values) and scales them with its kept equilibration, the
        same as a full update, in less time (0.03 against 0.08 ms for
        ``A`` at N = 50).
        """
        changes: dict[str, object] = {}
        if not np.array_equal(p.q, self.q):
            changes["q"] = p.q
        for name, new, old in (("b", p.b, self.b), ("A", p.A.data, self.a_data)):
            diff = np.flatnonzero(new != old)
            if diff.size:
                changes[name] = new if 2 * diff.size > new.size else (diff, new[diff])
        if changes:
            self.solver.update(**changes)
        self.q, self.b, self.a_data = p.q.copy(), p.b.copy(), p.A.data.copy()


def _solver(
    p: ConeProgram, settings: ClarabelSettings, slots: dict | None
) -> clarabel.DefaultSolver:
    """A solver holding ``p``'s data: the kept one updated, or a new one."""
    key = ("clarabel", settings)
    kept = None if slots is None else slots.get(key)
    if kept is not None:
        kept.update(p)
        return kept.solver
    n = p.shape[1]
    P = p.P if p.P is not None else sp.csc_matrix((n, n))
    solver = clarabel.DefaultSolver(P, p.q, p.A, p.b, _cones(p), _settings(settings))
    if slots is not None and p.P is None:
        slots[key] = _Kept(solver, p.q.copy(), p.b.copy(), p.A.data.copy())
    return solver


def solve_clarabel(
    p: ConeProgram,
    settings: ClarabelSettings = ClarabelSettings(),
    slots: dict | None = None,
) -> ConeSolution:
    """Solve ``p``; infeasibility is a status, any other failure raises.

    ``slots``: where to keep the solver for the next program of the same
    sparsity (`parametric.Workspace.solvers`), or None for a one-off solve.

    Raises:
        SolverFailed: the solver stopped without an answer (iteration or
            time limit, numerical trouble, dual infeasibility).
    """
    t0 = time.perf_counter()
    solver = _solver(p, settings, slots)
    sol = solver.solve()
    solve_s = time.perf_counter() - t0
    raw = str(sol.status)
    status = _STATUS.get(raw)
    if status is None:
        if slots is not None:
            slots.pop(("clarabel", settings), None)
        raise SolverFailed("clarabel", raw, p)
    return ConeSolution(
        status=status,
        solver_status=raw,
        z=np.asarray(sol.x),
        dual=np.asarray(sol.z),
        objective=float(sol.obj_val),
        iterations=int(sol.iterations),
        solve_s=solve_s,
    )
