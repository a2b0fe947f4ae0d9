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

`airborne` decides; `take_over` acts, through the flight's public
`offboard.flight.session.Session` and a `LandingWorker`, and gives the
runner the landing to fly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from offboard.flight.landing import LandingWorker
from offboard.flight.link.mavlink_phases import command_until
from offboard.flight.link.vehicle_link import SET_MODE_OFFBOARD, VehicleLink
from offboard.flight.link.vehicle_state import VehicleState
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.session import Session, SetpointSource
from offboard.flight_plan import FlightPlan, Reference
from offboard.guidance.step import Guidance, Setpoint
from protocol.enums import MavCmd, MavResult

TAKEOVER_PRESTREAM_S = 0.5
"""Vehicle s of hold-the-state setpoints before OFFBOARD is asked for: the
vehicle is descending on its own meanwhile, so shorter than a normal
pre-stream, yet longer than the offboard-loss timeout (0.4 s)."""
PLAN_TIMEOUT_S = 3.0
"""Vehicle s the landing may take to plan before the takeover gives up."""


def airborne(state: VehicleState) -> bool:
    """Armed and not known to be on the ground: a flight to take over."""
    return state.armed and state.landed is not True


def hold_current_state(
    session: Session, guidance: Guidance, gravity_world: np.ndarray
) -> SetpointSource:
    """Setpoints that keep doing what the vehicle does now (hover thrust).

    The returned source raises `FlightEnded` (TAKEN_OVER) once the vehicle
    has disarmed (it landed by itself).
    """
    hover_u = -np.asarray(gravity_world, float)

    def hold(t: float) -> Setpoint:
        if not session.vehicle.state.armed:
            raise FlightEnded(
                Outcome.TAKEN_OVER, "vehicle landed and disarmed by itself"
            )
        est = session.estimate(t)
        ref = Reference(est.position_world, est.velocity_world, hover_u, "takeover")
        battery_v = session.vehicle.state.battery_v
        return guidance.step(t, ref, est, session.yaw(), battery_v)

    return hold


def take_over(
    session: Session,
    guidance: Guidance,
    landing: LandingWorker,
    progress: Callable[[str], None],
) -> tuple[FlightPlan, float]:
    """Pre-stream, switch to OFFBOARD and plan the landing.

    Returns:
        The landing (flight time 0 = now, the hold kept the vehicle on its
        path meanwhile) and the vehicle time the takeover began, s.

    Raises:
        FlightEnded: OFFBOARD refused, the landing not planned in time, the
            vehicle disarmed by itself (TAKEN_OVER), or any flight fault.
    """
    progress("vehicle armed and in the air: taking over to land it")
    hold = hold_current_state(session, guidance, landing.mission.gravity)
    session.tick_until(lambda t: False, TAKEOVER_PRESTREAM_S, None, "", hold)
    link = session.vehicle
    assert isinstance(link, VehicleLink)  # MAVLink only (MavlinkPhases.takes_over)
    state = link.state

    def switched() -> bool:
        ack = state.take_ack(MavCmd.DO_SET_MODE)
        if ack is not None and ack.result == MavResult.ACCEPTED:
            state.mode = "OFFBOARD"  # the heartbeat will say so later
        return state.mode == "OFFBOARD"

    command_until(session, link, MavCmd.DO_SET_MODE, SET_MODE_OFFBOARD, switched,
                  Outcome.OFFBOARD_REJECTED, hold)  # fmt: skip
    t = session.now()
    est = session.estimate(t)
    landing.start(est.position_world, est.velocity_world, 0.0)
    session.tick_until(lambda _t: landing.done, PLAN_TIMEOUT_S,
                       Outcome.PLAN_INFEASIBLE, "takeover landing not planned",
                       hold)  # fmt: skip
    if landing.flight is None:
        raise FlightEnded(Outcome.PLAN_INFEASIBLE, f"takeover landing: {landing.error}")
    lag = session.now() - t
    progress(f"in OFFBOARD: landing from {est.position_world.round(3).tolist()}")
    return landing.flight.shifted(-lag), t
