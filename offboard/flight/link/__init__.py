"""The vehicle link as a flight uses it: one interface, MAVLink or CRTP behind it.

The session's tick loop (`offboard.flight.session`) and the runner's phases
(`offboard.flight.runner`) talk to a vehicle through a `Link` only:

- ``state``: the `VehicleState` its telemetry builds (clock, attitude,
  position fixes, landed);
- ``receive(timeout_s)``: take what arrived into ``state``;
- ``send_setpoint(t, sp)``: one guidance `Setpoint` at vehicle time ``t``;
- ``heartbeat(t)``: what the link does once a tick besides the setpoint;
- ``round_trip_s()``: the link's round trip in vehicle s as measured
  (MAVLink TIMESYNC), or None;
- ``control_lost()`` / ``link_lost()``: why the vehicle no longer flies the
  setpoints (OFFBOARD left) or the link is gone (cflib's connection lost),
  or None;
- ``rejected()``: refused input, for the summary;
- ``packet_log``: where every packet goes both ways (a tlog over MAVLink, a
  CRTP packet log over CRTP), or None;
- ``close()``.

What differs between the protocols beyond that is a phase's vehicle
actions, a `VehiclePhases` per link: connect, start (MAVLink: pre-stream,
OFFBOARD, arm; CRTP: unlock with zero setpoints), finish (disarm; zero
thrust until the motors stop) and abandon after a fault (NAV_LAND; stop
streaming and leave it to the Crazyflie's watchdog). Both are chosen from
the ``--connect`` URL in one place, `offboard.flight.link.link_choice`.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

from offboard.flight.link.vehicle_state import VehicleState
from offboard.guidance.step import Setpoint


class LinkKind(enum.Enum):
    """The protocol a vehicle is flown over; the value is the summary's ``link``."""

    MAVLINK = "mavlink"
    """``udpin:`` / ``udpout:``: SET_ATTITUDE_TARGET to a PX4-style vehicle."""
    CRTP = "crtp"
    """``udp://`` / ``radio://``: legacy setpoints to a Crazyflie through cflib."""


class Link(Protocol):
    """One vehicle over one link (see the module docstring)."""

    kind: LinkKind
    state: VehicleState

    @property
    def packet_log(self) -> Path | None:
        """Where every packet is written both ways, or None."""
        ...

    def receive(self, timeout_s: float) -> None:
        """Take what arrives within ``timeout_s`` wall s into ``state``."""
        ...

    def send_setpoint(self, t: float, sp: Setpoint) -> None:
        """Send ``sp`` as the setpoint at vehicle time ``t`` (s)."""
        ...

    def heartbeat(self, t: float) -> None:
        """Once a tick at vehicle time ``t`` (s), after the setpoint."""
        ...

    def round_trip_s(self) -> float | None:
        """The link's measured round trip in vehicle s, or None if unmeasured."""
        ...

    def control_lost(self) -> str | None:
        """Why the vehicle no longer flies our setpoints, or None."""
        ...

    def link_lost(self) -> str | None:
        """Why the link is gone for good, or None."""
        ...

    def rejected(self) -> dict[str, dict[str, int]]:
        """Refused input by kind and reason."""
        ...

    def close(self) -> None:
        """Close the link and its packet log (idempotent)."""
        ...


Idle = Callable[[float], Setpoint]
"""The setpoint to stream on the ground at vehicle time t (level, zero thrust)."""


class VehiclePhases(Protocol):
    """A runner phase's vehicle actions over one kind of link.

    Each raises `offboard.flight.outcome.FlightEnded` with its outcome.
    """

    takes_over: bool
    """A vehicle found flying at preflight is taken over (MAVLink only)."""

    def connect(self) -> None:
        """Reach the vehicle and hear its clock (NO_VEHICLE after the deadline)."""
        ...

    def start(self, idle: Idle) -> None:
        """From on the ground to ready to fly the first setpoint."""
        ...

    def finish(self, idle: Idle) -> None:
        """After touchdown: motors stopped (DISARM_FAILED otherwise)."""
        ...

    def abandon(self) -> None:
        """After a fault: no more setpoints; the vehicle's own failsafe acts."""
        ...
