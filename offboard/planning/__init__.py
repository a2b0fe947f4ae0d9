"""Lossless-convex trajectory planning (thesis chapters 2-3); no I/O here.

Everything the rest of `offboard` uses is exported here; the modules
behind it are the package's own.
"""

from offboard.planning.api import plan
from offboard.planning.backends import ClarabelSettings
from offboard.planning.convex import diagnose_mission
from offboard.planning.diagnosis import Diagnosis
from offboard.planning.errors import InfeasibleMission, PlanningError, SolverFailed
from offboard.planning.formulation import waypoint_node
from offboard.planning.nonconvex.result import ScpStats
from offboard.planning.nonconvex.swarm import METHODS, SwarmPlan, plan_swarm
from offboard.planning.plan import IntersampleCheck, Plan, SolveStats
from offboard.planning.settings import PlannerSettings

__all__ = [
    "METHODS",
    "ClarabelSettings",
    "Diagnosis",
    "InfeasibleMission",
    "IntersampleCheck",
    "Plan",
    "PlannerSettings",
    "PlanningError",
    "ScpStats",
    "SolveStats",
    "SolverFailed",
    "SwarmPlan",
    "diagnose_mission",
    "plan",
    "plan_swarm",
    "waypoint_node",
]
