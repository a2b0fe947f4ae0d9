"""What a backend returns: the raw solution of a `ConeProgram`."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


class SolveStatus(enum.Enum):
    """Backend-neutral outcome of one solve."""

    OPTIMAL = "optimal"
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    INFEASIBLE = "infeasible"

    @property
    def feasible(self) -> bool:
        """True when ``z`` is a usable solution."""
        return self is not SolveStatus.INFEASIBLE


@dataclass(frozen=True)
class ConeSolution:
    """One solve: primal ``z``, dual ``dual`` (a certificate if infeasible).

    Attributes:
        status: backend-neutral status.
        solver_status: the solver's own word for it.
        z: primal variables (NaN when infeasible).
        dual: dual variables, or empty if the backend gives none.
        objective: primal objective (NaN when infeasible).
        iterations: solver iterations.
        solve_s: setup + solve wall time, s.
    """

    status: SolveStatus
    solver_status: str
    z: np.ndarray
    dual: np.ndarray
    objective: float
    iterations: int
    solve_s: float
