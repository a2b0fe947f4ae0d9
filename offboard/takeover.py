"""Taking over a vehicle that is already flying: the runner restarted mid-flight.

When the runner dies in flight the vehicle's own failsafe lands it
(offboard loss -> AUTO.LAND). A runner started again against it finds it
armed and in the air (usually in AUTO.LAND) at preflight; instead of the
mission it then

1. streams setpoints that hold the *current* state (reference = the
   estimate's position and velocity, feed-forward = hover): zero tracking
   error, so the first attitude and thrust it commands are hover at the
   current state and switching to OFFBOARD causes no jump;
2. asks for OFFBOARD (the COMMAND_ACK is taken as the switch: the 1 Hz
   heartbeat would report it up to a second late);
3. plans a landing from the estimated position and velocity at that
   instant (`offboard.flight_plan.landing_from`, in a worker thread while
   the hold setpoints go on: planning takes 20-80 ms of wall time, several
   times that in vehicle time on an accelerated SITL, longer than the
   vehicle's offboard-loss timeout), starts it as far in as the planning
   took (the hold kept the vehicle on that path: constant velocity), flies
   it and disarms, with every fault check of a normal flight.

It never arms: a vehicle that disarms on its own (it landed first) ends the
takeover. The outcome is ``TAKEN_OVER`` and the summary says
``"takeover": true``.

The functions here drive a `offboard.runner.Runner` through its tick loop
(`airborne` decides; `take_over` acts); they keep the runner's session
logic in one place and this branch in its own file.
"""

from __future__ import annotations

import dataclasses
import threading
from typing import TYPE_CHECKING

from offboard.flight_plan import FlightPlan, Reference
from offboard.guidance import Setpoint
from offboard.outcome import Outcome
from offboard.vehicle_state import VehicleState

if TYPE_CHECKING:  # the runner imports this module
    from offboard.runner import Runner

CMD_DO_SET_MODE = 176
PX4_OFFBOARD = 6
MAV_RESULT_ACCEPTED = 0
TAKEOVER_PRESTREAM_S = 0.5
"""Vehicle s of hold-the-state setpoints before OFFBOARD is asked for: the
vehicle is descending on its own meanwhile, so shorter than a normal
pre-stream, yet longer than the offboard-loss timeout (0.4 s)."""
PLAN_TIMEOUT_S = 3.0
"""Vehicle s the landing may take to plan before the takeover gives up."""


def airborne(state: VehicleState) -> bool:
    """Armed and not known to be on the ground: a flight to take over."""
    return state.armed and state.landed is not True


def hold_current_state(runner: Runner, t: float) -> Setpoint:
    """The setpoint that keeps doing what the vehicle does now (hover thrust).

    Raises:
        FlightEnded: the vehicle has disarmed (it landed by itself).
    """
    if not runner.state.armed:
        _end(Outcome.TAKEN_OVER, "vehicle landed and disarmed by itself")
    est = runner.observer.estimate(t)
    hover_u = -runner.mission.gravity
    ref = Reference(est.position_world, est.velocity_world, hover_u, "takeover")
    return runner.guidance.step(t, ref, est, runner._yaw())


def take_over(runner: Runner) -> None:
    """Pre-stream, switch to OFFBOARD and plan the landing; `Runner._fly` flies it."""
    runner.progress("vehicle armed and in the air: taking over to land it")
    hold = lambda t: hold_current_state(runner, t)  # noqa: E731
    runner._tick_until(lambda t: False, TAKEOVER_PRESTREAM_S, None, "", hold)

    def switched() -> bool:
        ack = runner.state.take_ack(CMD_DO_SET_MODE)
        if ack is not None and ack.result == MAV_RESULT_ACCEPTED:
            runner.state.mode = "OFFBOARD"  # the heartbeat will say so later
        return runner.state.mode == "OFFBOARD"

    runner._command_until(CMD_DO_SET_MODE, (1.0, float(PX4_OFFBOARD)), switched,
                          Outcome.OFFBOARD_REJECTED, hold)  # fmt: skip
    t = runner._now()
    est = runner.observer.estimate(t)
    planned: dict[str, object] = {}
    args = (est.position_world, est.velocity_world, 0.0, planned)
    worker = threading.Thread(target=runner._plan_landing, args=args, daemon=True)
    worker.start()
    runner._tick_until(lambda _t: not worker.is_alive(), PLAN_TIMEOUT_S,
                       Outcome.PLAN_INFEASIBLE, "takeover landing not planned",
                       hold)  # fmt: skip
    if "error" in planned:
        _end(Outcome.PLAN_INFEASIBLE, f"takeover landing: {planned['error']}")
    lag = runner._now() - t
    runner.flight = _started_ago(planned["flight"], lag)  # type: ignore[arg-type]
    runner._landing = True
    runner.log.segments = [s.name for s in runner.flight.segments]
    runner.log.armed_t = t
    runner.progress(f"in OFFBOARD: landing from {est.position_world.round(3).tolist()}")


def _started_ago(flight: FlightPlan, lag_s: float) -> FlightPlan:
    """``flight`` with every segment ``lag_s`` earlier (flight time 0 = now)."""
    segments = tuple(
        dataclasses.replace(s, start_t=s.start_t - lag_s) for s in flight.segments
    )
    return FlightPlan(segments, flight.gravity)


def _end(outcome: Outcome, reason: str) -> None:
    """End the session with ``outcome`` (the runner's own exception)."""
    from offboard.runner import FlightEnded  # runner imports this module

    raise FlightEnded(outcome, reason)
