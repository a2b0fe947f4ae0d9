"""Offboard guidance for quadrotors over MAVLink.

``load_mission(path) -> Mission`` and ``plan(mission) -> Plan`` are the
planner's public API; see README.md for the rest.
"""

from offboard.mission.file import load_mission, shipped_missions
from offboard.mission.model import Mission, MissionError, TimeMode, VehicleLimits
from offboard.planning import (
    Diagnosis,
    InfeasibleMission,
    Plan,
    PlannerSettings,
    PlanningError,
    SolverFailed,
    plan,
)

__all__ = [
    "Diagnosis",
    "InfeasibleMission",
    "Mission",
    "MissionError",
    "Plan",
    "PlannerSettings",
    "PlanningError",
    "SolverFailed",
    "TimeMode",
    "VehicleLimits",
    "load_mission",
    "plan",
    "shipped_missions",
]
