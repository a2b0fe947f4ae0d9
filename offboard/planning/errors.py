"""Planning errors: infeasible missions carry their diagnosis."""

from __future__ import annotations

from offboard.planning.diagnosis import Diagnosis
from offboard.planning.program import ConeProgram


class PlanningError(RuntimeError):
    """The planner could not produce a plan."""


class InfeasibleMission(PlanningError):
    """No trajectory satisfies the mission; ``diagnosis`` says why."""

    def __init__(self, diagnosis: Diagnosis):
        self.diagnosis = diagnosis
        super().__init__(diagnosis.message)


class SolverFailed(PlanningError):
    """The solver stopped without an answer (not an infeasibility proof).

    ``program`` is kept so a caller can save it for a bug report.
    """

    def __init__(self, backend: str, status: str, program: ConeProgram | None = None):
        self.backend = backend
        self.status = status
        self.program = program
        super().__init__(f"{backend} stopped with status {status!r}")
