"""Solve a quadratic `ConeProgram` (no SOC rows) through qpsolvers."""

from __future__ import annotations

import time
import warnings

import numpy as np
import qpsolvers

from offboard.planning.errors import SolverFailed
from offboard.planning.program import ConeProgram
from offboard.planning.solution import ConeSolution, SolveStatus


def available_solvers() -> list[str]:
    """QP solvers qpsolvers can use on this machine."""
    return sorted(qpsolvers.available_solvers)


def solve_qpsolvers(
    p: ConeProgram,
    solver: str = "clarabel",
    initvals: np.ndarray | None = None,
    options: dict[str, object] | None = None,
) -> ConeSolution:
    """Solve ``min 1/2 z'Pz + q'z, A_eq z = b_eq, G z <= h`` with ``solver``.

    ``initvals`` is the initial guess of z (a warm start: OSQP uses it,
    interior-point solvers ignore it); ``options`` go to the solver as
    keyword settings.

    The zero-cone rows of ``p`` are the equalities, the nonnegative rows
    the inequalities. qpsolvers reports no infeasibility certificate, so a
    solve that finds nothing is reported as INFEASIBLE; the planner's
    diagnosis then re-checks with the conic program.

    Raises:
        SolverFailed: ``p`` has second-order cones, or ``solver`` is not
            installed.
    """
    if p.soc_dims:
        raise SolverFailed(f"qpsolvers:{solver}", "program has SOC rows", p)
    if solver not in qpsolvers.available_solvers:
        raise SolverFailed(
            f"qpsolvers:{solver}",
            f"not installed (available: {', '.join(available_solvers())})",
            p,
        )
    eq = slice(0, p.n_zero)
    ineq = slice(p.n_zero, p.n_zero + p.n_nonneg)
    A = p.A.tocsr()
    problem = qpsolvers.Problem(
        P=p.P, q=p.q, G=A[ineq].tocsc(), h=p.b[ineq], A=A[eq].tocsc(), b=p.b[eq]
    )
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # the status below says what they would
        warnings.simplefilter("ignore")
        sol = qpsolvers.solve_problem(
            problem, solver=solver, initvals=initvals, **(options or {})
        )
    solve_s = time.perf_counter() - t0
    found = bool(sol.found) and sol.x is not None
    n = p.shape[1]
    z = np.asarray(sol.x) if found else np.full(n, np.nan)
    return ConeSolution(
        status=SolveStatus.OPTIMAL if found else SolveStatus.INFEASIBLE,
        solver_status="found" if found else "not found",
        z=z,
        dual=np.empty(0),
        objective=float(0.5 * z @ (p.P @ z) + p.q @ z) if found else float("nan"),
        iterations=0,  # qpsolvers does not report iterations uniformly
        solve_s=solve_s,
    )
