"""Lossless-convex trajectory planning (thesis chapters 2-3); no I/O here."""

from offboard.planning.diagnosis import Diagnosis
from offboard.planning.errors import InfeasibleMission, PlanningError, SolverFailed
from offboard.planning.plan import IntersampleCheck, Plan, SolveStats
from offboard.planning.planner import PlannerSettings, diagnose_mission, plan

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
