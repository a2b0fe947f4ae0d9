"""Lossless-convex trajectory planning (thesis chapters 2-3); no I/O here."""

from offboard.planning.api import PlannerSettings, diagnose_mission, plan
from offboard.planning.diagnosis import Diagnosis
from offboard.planning.errors import InfeasibleMission, PlanningError, SolverFailed
from offboard.planning.plan import IntersampleCheck, Plan, SolveStats

__all__ = [
    "Diagnosis",
    "InfeasibleMission",
    "IntersampleCheck",
    "Plan",
    "PlannerSettings",
    "PlanningError",
    "SolveStats",
    "SolverFailed",
    "diagnose_mission",
    "plan",
]
