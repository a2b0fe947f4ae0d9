"""The phases' vehicle actions over MAVLink (a PX4-style vehicle).

- connect: the companion computer's heartbeat every second (a ``udpout``
  link must speak first) until the vehicle is heard and its clock synced,
  within ``connect_timeout_s`` wall s (NO_VEHICLE); then the link listens
  to the vehicle's address only, SYS_STATUS is asked for every
  `BATTERY_INTERVAL_S` (its battery voltage: guidance compensates a cell the
  vehicle does not, `offboard.guidance.battery_sag`; a vehicle that refuses
  keeps its own rate) and its round trip is measured (TIMESYNC, up to
  `ROUND_TRIP_WAIT_S`; a vehicle that does not answer flies on the lab's
  figure, `offboard.guidance.gain_design.loop_delay_s`);
- start: idle setpoints for ``prestream_s``, OFFBOARD requested (retried
  every `RETRY_S`, OFFBOARD_REJECTED), armed (ARM_REJECTED);
- finish: disarmed (DISARM_FAILED);
- abandon: after a fault, one NAV_LAND if armed, so the vehicle's own
  failsafe lands it.

`command_until` sends a COMMAND_LONG every `RETRY_S` while streaming
until it takes effect (the takeover uses it too).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from offboard.flight.link import Idle
from offboard.flight.link.vehicle_link import SET_MODE_OFFBOARD, VehicleLink
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.session import RETRY_S, Session, SetpointSource
from offboard.guidance.step import Setpoint
from protocol.enums import MavCmd, MavMessageId

HEARTBEAT_WHILE_CONNECTING_S = 1.0
"""Wall s between two heartbeats while the vehicle is not heard yet."""
ROUND_TRIP_WAIT_S = 1.0
"""Vehicle s the connection waits for the link's round trip to be measured."""
BATTERY_INTERVAL_S = 0.1
"""SYS_STATUS's period asked for, vehicle s (PX4's default on a GCS link: 1 s)."""


def command_until(
    session: Session,
    link: VehicleLink,
    command: MavCmd,
    params: tuple[float, ...],
    done: Callable[[], bool],
    outcome: Outcome,
    setpoint: SetpointSource,
) -> None:
    """Send ``command`` every `RETRY_S`, streaming, until ``done()``.

    Raises:
        FlightEnded: ``outcome`` after ``mode_timeout_s``, or a fault.
    """
    next_send = [0.0]

    def step(t: float) -> Setpoint:
        if t >= next_send[0]:
            link.send_command(command, params)
            next_send[0] = t + RETRY_S
        return setpoint(t)

    session.tick_until(lambda t: done(), session.config.mode_timeout_s, outcome,
                       f"command {int(command)} not accepted", step)  # fmt: skip


class MavlinkPhases:
    """The vehicle actions of a flight over one `VehicleLink`."""

    takes_over = True

    def __init__(
        self, session: Session, link: VehicleLink, progress: Callable[[str], None]
    ):
        self.session = session
        self.link = link
        self.progress = progress

    def connect(self) -> None:
        """Heartbeats until the vehicle is heard (see the module docstring).

        Raises:
            FlightEnded: NO_VEHICLE after the deadline; INTERRUPTED.
        """
        state, config = self.link.state, self.session.config
        end = time.monotonic() + config.connect_timeout_s
        next_beat = 0.0
        while not (state.system_id is not None and state.clock.synced):
            if time.monotonic() >= next_beat:
                next_beat = time.monotonic() + HEARTBEAT_WHILE_CONNECTING_S
                self.link.send_heartbeat()
            if time.monotonic() > end:
                limit = config.connect_timeout_s
                raise FlightEnded(
                    Outcome.NO_VEHICLE, f"no heartbeat within {limit:g} s"
                )
            if self.session.stop.is_set():
                raise FlightEnded(Outcome.INTERRUPTED, "interrupted while connecting")
            self.session.receive(0.05)
        self.link.pin_vehicle()
        self.progress(f"connected to system {state.system_id}")
        interval_us = BATTERY_INTERVAL_S * 1e6
        self.link.send_command(
            MavCmd.SET_MESSAGE_INTERVAL, (float(MavMessageId.SYS_STATUS), interval_us)
        )
        measured = lambda t: self.link.round_trip_s() is not None  # noqa: E731
        self.session.tick_until(measured, ROUND_TRIP_WAIT_S, None, "")

    def start(self, idle: Idle) -> None:
        """Pre-stream, OFFBOARD, arm.

        Raises:
            FlightEnded: OFFBOARD_REJECTED, ARM_REJECTED, or a fault.
        """
        s, state = self.session, self.link.state
        s.tick_until(lambda t: False, s.config.prestream_s, None, "", idle)
        offboard = lambda: state.mode == "OFFBOARD"  # noqa: E731
        armed = lambda: state.armed  # noqa: E731
        command_until(s, self.link, MavCmd.DO_SET_MODE, SET_MODE_OFFBOARD, offboard,
                      Outcome.OFFBOARD_REJECTED, idle)  # fmt: skip
        command_until(s, self.link, MavCmd.COMPONENT_ARM_DISARM, (1.0,), armed,
                      Outcome.ARM_REJECTED, idle)  # fmt: skip
        self.progress("armed in OFFBOARD")

    def finish(self, idle: Idle) -> None:
        """Disarm.

        Raises:
            FlightEnded: DISARM_FAILED, or a fault.
        """
        state = self.link.state
        command_until(self.session, self.link, MavCmd.COMPONENT_ARM_DISARM, (0.0,),
                      lambda: not state.armed, Outcome.DISARM_FAILED,
                      idle)  # fmt: skip

    def abandon(self) -> None:
        """No more setpoints; one NAV_LAND so the vehicle lands."""
        state = self.link.state
        if state.armed and state.system_id is not None:
            self.link.send_command(MavCmd.NAV_LAND)
