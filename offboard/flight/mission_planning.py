"""The flight's plans as the runner needs them: each failure a named outcome.

`plan_mission` plans the mission with the flight's margins (or stretches
it, ``--stretch``); `plan_take_off_and_landing` wraps it in the take-off,
hold and landing (`offboard.flight_plan.build_flight`). A planner's
exception becomes a `FlightEnded` (`planning_ended`): infeasible as written
(PLAN_INFEASIBLE, with the diagnosis), infeasible only with the margins
(MARGINS_INFEASIBLE, with the minimum tf under them) or solver trouble
(SOLVER_FAILED): never a traceback.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight_plan import FlightPlan, build_flight
from offboard.flight_plan.stretch import (
    FlownPlan,
    Margins,
    MarginsInfeasible,
    plan_with_margins,
)
from offboard.mission.model import Mission, MissionError
from offboard.planning import InfeasibleMission, Plan, PlanningError, SolverFailed
from offboard.planning.progress import announce_if_slow, mission_line


def planning_ended(exc: Exception, what: str) -> FlightEnded:
    """A planner's exception as the flight's end: infeasible, or solver trouble."""
    if isinstance(exc, InfeasibleMission | MissionError):
        return FlightEnded(Outcome.PLAN_INFEASIBLE, str(exc))
    if isinstance(exc, SolverFailed):  # no plan to fly; the program not saved
        return FlightEnded(Outcome.SOLVER_FAILED, f"{what}: solver trouble: {exc}")
    return FlightEnded(Outcome.SOLVER_FAILED, f"{what}: planner trouble: {exc}")


def plan_mission(
    mission: Mission, margins: Margins, stretch: bool, progress: Callable[[str], None]
) -> FlownPlan:
    """`plan_with_margins` of ``mission``; a progress line if it takes long.

    Raises:
        FlightEnded: MARGINS_INFEASIBLE, PLAN_INFEASIBLE or SOLVER_FAILED.
    """
    try:
        with announce_if_slow(mission_line(margins.apply(mission)), progress):
            return plan_with_margins(mission, margins, stretch)
    except MarginsInfeasible as exc:
        raise FlightEnded(Outcome.MARGINS_INFEASIBLE, str(exc)) from None
    except (PlanningError, MissionError) as exc:
        raise planning_ended(exc, "mission") from None


def plan_take_off_and_landing(
    limited: Mission, mission_plan: Plan, ground: np.ndarray | None, hold_s: float
) -> FlightPlan:
    """Take-off (from ``ground``), the mission, hold and landing (`build_flight`).

    Args:
        limited: the mission with the flight's jerk limit.
        mission_plan: its plan (`plan_mission`).
        ground: where the vehicle rests, world, m; None: it hovers at the start.
        hold_s: the hover at the goal before the landing, s.

    Raises:
        FlightEnded: PLAN_INFEASIBLE or SOLVER_FAILED (take-off or landing).
    """
    try:
        return build_flight(limited, mission_plan, ground, hold_s)
    except (PlanningError, MissionError) as exc:
        raise planning_ended(exc, "take-off and landing") from None
