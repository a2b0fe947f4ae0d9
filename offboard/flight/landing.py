"""A landing planned in a worker thread while the setpoints go on.

Planning a landing from the current state takes 20-80 ms of wall time,
several times that in vehicle time on an accelerated SITL: longer than the
vehicle's offboard-loss timeout if the ticks waited. So the landing is
planned in a thread while the flight streams on (Ctrl-C in flight: the
current plan; a takeover: hold-the-state setpoints) and is taken once
ready, starting at the flight time it was planned for.

`interrupt_landing` is the Ctrl-C in flight: a landing planned from where
the plan will be a little ahead, taken once the flight gets there.
"""

from __future__ import annotations

import threading

import numpy as np

from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight_plan import FlightPlan, landing_from
from offboard.mission.model import Mission
from offboard.planning import PlanningError

LANDING_LEAD_S = 0.5
"""A Ctrl-C landing starts this far ahead on the plan, vehicle s, ..."""
LANDING_WALL_S = 0.3
"""... or this much wall time ahead, if longer (an accelerated vehicle clock,
a loaded machine: its planning takes tens of ms of wall time)."""


class LandingWorker:
    """One landing of ``mission`` (with the flight's limits), planned in a thread.

    Attributes:
        flight: the landing once planned (segments from ``start_ft`` on).
        error: why it could not be planned, once that is known (infeasible,
            a state the planner refuses, a solver failure).
    """

    def __init__(self, mission: Mission):
        self.mission = mission
        self.flight: FlightPlan | None = None
        self.error: str | None = None
        self._thread: threading.Thread | None = None

    def start(
        self, position_world: np.ndarray, velocity_world: np.ndarray, start_ft: float
    ) -> None:
        """Plan the landing from (position m, velocity m/s) at flight time start_ft."""
        args = (np.array(position_world), np.array(velocity_world), start_ft)
        self._thread = threading.Thread(target=self._plan, args=args, daemon=True)
        self._thread.start()

    @property
    def started(self) -> bool:
        """`start` was called."""
        return self._thread is not None

    @property
    def done(self) -> bool:
        """Started and finished: `flight` or `error` is set."""
        return self._thread is not None and not self._thread.is_alive()

    def _plan(self, position: np.ndarray, velocity: np.ndarray, ft: float) -> None:
        """The thread: a landing, or why not (never an exception out of the thread).

        A state the planner refuses (outside the room: a `MissionError`) or
        a solver failure is an error like an infeasible landing: the
        runner then ends the flight and the vehicle's failsafe lands it.
        """
        try:
            self.flight = landing_from(self.mission, position, velocity, 0.0, ft)
        except (PlanningError, ValueError) as exc:
            self.error = str(exc)


def interrupt_landing(
    worker: LandingWorker, flight: FlightPlan, ft: float, clock_rate: float
) -> FlightPlan | None:
    """Ctrl-C in flight: the landing to fly from flight time ``ft`` on, once ready.

    The first call starts planning it in ``worker`` while the current plan
    is flown on, from the reference state `LANDING_LEAD_S` ahead (or
    `LANDING_WALL_S` of wall time at the vehicle clock's ``clock_rate``),
    and it starts there: the vehicle flies on along the plan meanwhile, so
    the landing starts where it will be, not where it was (planned from the
    state at the key press, a landing began up to 0.2 m behind a moving
    vehicle). Later calls return it once planned and reached, else None.

    Raises:
        FlightEnded: PLAN_INFEASIBLE, no landing could be planned (the
            vehicle's own failsafe lands it).
    """
    if not worker.started:
        ahead_ft = ft + max(LANDING_LEAD_S, LANDING_WALL_S * clock_rate)
        ahead = flight.reference(ahead_ft)
        worker.start(ahead.position, ahead.velocity, ahead_ft)
        return None
    if not worker.done:
        return None
    if worker.flight is None:
        raise FlightEnded(Outcome.PLAN_INFEASIBLE, f"landing: {worker.error}")
    if ft < worker.flight.segments[0].start_t:
        return None  # not there yet: the current plan leads to its start
    return worker.flight
