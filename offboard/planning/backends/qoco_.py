"""Solve a `ConeProgram` with QOCO's interior-point method (qoco 0.3.2).

QOCO takes ``min 1/2 x'Px + c'x  s.t.  A x = b,  G x <=_K h`` with K a
nonnegative orthant followed by second-order cones: the program's zero-cone
rows are (A, b) and the rest (G, h), the same rows as Clarabel's. Given a
``slots`` dict (a `parametric.Workspace`'s ``solvers``) the QOCO object is
kept there and a later program of the same sparsity goes through
``update_vector_data`` / ``update_matrix_data`` (no new setup). No warm
start: QOCO's interior point starts from its own point every solve.

QOCO 0.3.2's first solve of a new solver sometimes stops without an
answer (``QOCO_MAX_ITER`` at 50 or 200 iterations, ``QOCO_NUMERICAL_ERROR``
after 6, on table_4_2 at N = 200) where the next call on the same object
solves in 17-18: a new solver that fails is called once more before the
answer goes to Clarabel.

QOCO has no infeasibility detection (``shared/notes/solvers.md`` §4, §7):
an infeasible program runs to its iteration limit. So QOCO gets a small
limit (``QocoSettings.max_iter``; a solvable plan takes 12-20) and any
status but solved hands the same program to Clarabel, which proves
infeasibility or solves it; the solution says who answered
(``solver_status`` "qoco:QOCO_MAX_ITER -> clarabel:PrimalInfeasible").
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import qoco

from offboard.planning.backends.clarabel_ import ClarabelSettings, solve_clarabel
from offboard.planning.program import ConeProgram
from offboard.planning.solution import ConeSolution, SolveStatus

_STATUS = {
    "QOCO_SOLVED": SolveStatus.OPTIMAL,
    "QOCO_SOLVED_INACCURATE": SolveStatus.OPTIMAL_INACCURATE,
}


@dataclass(frozen=True)
class QocoSettings:
    """QOCO's settings the planner sets.

    ``tol`` is QOCO's abstol and reltol: 1e-8, not its default 1e-7, at
    which a seeded mission's plan (screened, velocities recovered from the
    positions' differences) was off the dynamics by 1.8e-6 m/s, over the
    1e-6 every backend is checked to (4.2e-7 at 1e-8); ``max_iter`` is low
    because QOCO cannot prove
    infeasibility (Clarabel answers then).
    """

    tol: float = 1e-8
    max_iter: int = 50


@dataclass
class _Kept:
    """A set-up QOCO solver and where A's entries go in its A and G."""

    solver: qoco.QOCO
    eq: np.ndarray  # mask over A.data: entries of zero-cone rows


def _setup(p: ConeProgram, s: QocoSettings) -> _Kept:
    """A new QOCO solver holding ``p``."""
    nz = p.n_zero
    csr = p.A.tocsr()
    A_eq, G = csr[:nz].tocsc(), csr[nz:].tocsc()
    solver = qoco.QOCO()
    solver.setup(
        p.shape[1], G.shape[0], nz, p.P, p.q,
        A_eq if nz else None, p.b[:nz] if nz else None,
        G, p.b[nz:], p.n_nonneg, len(p.soc_dims),
        np.asarray(p.soc_dims, np.int32),
        verbose=0, abstol=s.tol, reltol=s.tol, max_iters=s.max_iter,
    )  # fmt: skip
    return _Kept(solver, p.A.indices < nz)


def _update(kept: _Kept, p: ConeProgram) -> None:
    """Give ``kept`` the data of ``p`` (same sparsity)."""
    nz = p.n_zero
    data = p.A.data
    kept.solver.update_vector_data(c=p.q, b=p.b[:nz], h=p.b[nz:])
    kept.solver.update_matrix_data(A=data[kept.eq], G=data[~kept.eq])


def solve_qoco(
    p: ConeProgram,
    settings: QocoSettings = QocoSettings(),
    reference: ClarabelSettings | None = None,
    slots: dict | None = None,
) -> ConeSolution:
    """Solve ``p`` with QOCO; Clarabel (``reference``) answers when QOCO cannot.

    Raises:
        SolverFailed: neither QOCO nor Clarabel found an answer.
    """
    key = ("qoco", settings)
    t0 = time.perf_counter()
    kept = None if slots is None else slots.get(key)
    fresh = kept is None or p.P is not None
    if fresh:
        kept = _setup(p, settings)
        if slots is not None and p.P is None:
            slots[key] = kept
    else:
        _update(kept, p)
    sol = kept.solver.solve()
    if fresh and sol.status not in _STATUS:  # a new solver's first call: once more
        sol = kept.solver.solve()
    solve_s = time.perf_counter() - t0
    status = _STATUS.get(sol.status)
    if status is None:  # no certificate from QOCO: Clarabel decides
        if slots is not None:
            slots.pop(key, None)
        ref = solve_clarabel(p, reference or ClarabelSettings(), slots)
        return ConeSolution(
            status=ref.status,
            solver_status=f"qoco:{sol.status} -> clarabel:{ref.solver_status}",
            z=ref.z,
            dual=ref.dual,
            objective=ref.objective,
            iterations=int(sol.iters) + ref.iterations,
            solve_s=solve_s + ref.solve_s,
        )
    return ConeSolution(
        status=status,
        solver_status=sol.status,
        z=np.asarray(sol.x, float).copy(),
        dual=np.concatenate([np.asarray(sol.y, float), np.asarray(sol.z, float)]),
        objective=float(sol.obj),
        iterations=int(sol.iters),
        solve_s=solve_s,
    )
