"""The vehicle as the runner talks to it: telemetry in, commands and setpoints out.

`VehicleLink` owns the UDP link to the vehicle (with its codec, signing and
tlog) and the `VehicleState` its telemetry builds, and speaks the few
things guidance says to a vehicle: the companion computer's heartbeat,
COMMAND_LONG (mode, arm, disarm, land), PARAM_REQUEST_READ and
SET_ATTITUDE_TARGET. Frames are
converted where the values are made (`offboard.guidance`): the setpoint
already holds ``q_ned_frd`` and normalised thrust.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from offboard.flight.link import LinkKind
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_state import VehicleState
from offboard.flight.position_source import PositionFixes
from offboard.guidance.step import Setpoint
from protocol.codec import Codec
from protocol.enums import MavAutopilot, MavCmd, MavComponent, MavType
from protocol.link import UdpLink
from protocol.messages import (
    CommandLong,
    Heartbeat,
    ParamRequestRead,
    SetAttitudeTarget,
    Timesync,
)
from protocol.modes import MavState, Px4MainMode
from protocol.signing import SigningConfig, load_signing_key
from protocol.tlog import TlogWriter

OWN_SYSID = 245
"""The guidance process's system id (a companion computer of its own)."""
OWN_COMPID = MavComponent.ONBOARD_COMPUTER
HEARTBEAT_S = 1.0
"""Interval of the companion computer's heartbeat, s."""
TIMESYNC_S = 0.05
"""Interval of the TIMESYNC requests until the round trip is measured, vehicle s ..."""
TIMESYNC_MEASURED_S = 1.0
"""... and after (the link's statistics keep following it)."""
MIN_RTT_SAMPLES = 5
"""Round trips needed before `VehicleLink.round_trip_s` answers."""
SET_MODE_OFFBOARD = (1.0, float(Px4MainMode.OFFBOARD))
"""DO_SET_MODE params: custom mode enabled, PX4 main mode OFFBOARD."""


class VehicleLink:
    """One vehicle over one UDP link (a `offboard.flight.link.Link`).

    Args:
        connect: ``udpin:HOST:PORT`` (listen) or ``udpout:HOST:PORT``.
        sysid: the vehicle's system id, or None for the first autopilot heard.
        rejections: where refused telemetry is counted.
        signing_key: a MAVLink 2 signing key file, or None.
        tlog: write every frame both ways here, or None.
        positions: the position streams and the choice among them
            (`offboard.flight.position_source`); None: motion capture.
    """

    def __init__(
        self,
        connect: str,
        sysid: int | None,
        rejections: Rejections,
        signing_key: Path | None = None,
        tlog: Path | None = None,
        positions: PositionFixes | None = None,
    ):
        signing = None
        if signing_key is not None:
            signing = SigningConfig(key=load_signing_key(signing_key))
        self._tlog = TlogWriter(tlog) if tlog else None
        self._tlog_path = tlog
        codec = Codec(OWN_SYSID, OWN_COMPID, signing)
        self.link = UdpLink(connect, codec, self._tlog)
        self.rejections = rejections
        self.state = VehicleState(sysid, rejections, positions)
        self._next_heartbeat = 0.0
        self._next_timesync = 0.0

    kind = LinkKind.MAVLINK

    @property
    def packet_log(self) -> Path | None:
        """The tlog, or None."""
        return self._tlog_path

    def receive(self, timeout_s: float) -> None:
        """Take what arrives within ``timeout_s`` wall s into `state`."""
        wall = time.monotonic()
        for rx in self.link.recv(max(0.0, timeout_s)):
            self.state.accept(rx, wall)
        self.rejections.follow("decode:", self.link.codec.rejected)

    def pin_vehicle(self) -> None:
        """Listen to the vehicle's address only (nobody else can redirect us)."""
        sysid = self.state.system_id
        autopilot = MavComponent.AUTOPILOT
        address = (
            self.link.peer_address(sysid, autopilot) if sysid is not None else None
        )
        if self.link.url.mode == "udpin" and address is not None:
            self.link.pin_peer(address)

    def send_setpoint(self, t: float, sp: Setpoint) -> None:
        """SET_ATTITUDE_TARGET stamped at vehicle time ``t`` (s)."""
        self.link.send(SetAttitudeTarget(
            time_boot_ms=int(t * 1000), target_system=self.state.system_id,
            target_component=MavComponent.AUTOPILOT, type_mask=sp.type_mask,
            q_ned_frd=tuple(float(c) for c in sp.q_ned_frd), thrust=float(sp.thrust),
            rates_frd=(0.0, 0.0, float(sp.body_yaw_rate_frd)),
        ))  # fmt: skip

    def send_command(self, command: MavCmd, params: tuple[float, ...] = ()) -> None:
        """COMMAND_LONG ``command`` with ``params`` (param1 first) to the autopilot."""
        values = {f"param{i + 1}": v for i, v in enumerate(params)}
        self.link.send(CommandLong(target_system=self.state.system_id,
                                   target_component=MavComponent.AUTOPILOT,
                                   command=command, **values))  # fmt: skip

    def send_param_read(self, name: str) -> None:
        """PARAM_REQUEST_READ of the parameter ``name`` (by name: index -1)."""
        self.link.send(ParamRequestRead(target_system=self.state.system_id,
                                        target_component=MavComponent.AUTOPILOT,
                                        param_id=name, param_index=-1))  # fmt: skip

    def heartbeat(self, t: float) -> None:
        """The heartbeat and a TIMESYNC request, each if due at vehicle time ``t``."""
        if t >= self._next_heartbeat:
            self._next_heartbeat = t + HEARTBEAT_S
            self.send_heartbeat()
        if t >= self._next_timesync:
            measured = len(self.link.recent_rtt_s()) >= MIN_RTT_SAMPLES
            self._next_timesync = t + (TIMESYNC_MEASURED_S if measured else TIMESYNC_S)
            self.link.send(Timesync(tc1=0, ts1=time.monotonic_ns()))

    def round_trip_s(self) -> float | None:
        """The link's round trip in vehicle s, or None before enough replies.

        The 90th percentile of the recent TIMESYNC round trips (wall s)
        times the vehicle clock's rate; None before `MIN_RTT_SAMPLES`
        replies (a vehicle that does not answer).

        The guidance clock follows the telemetry's stamps, so the way down
        is invisible in a fix's latency; this is what the setpoints and the
        fixes spend on the link together (`offboard.guidance.gain_design`).
        """
        rtt = self.link.recent_rtt_s()
        if len(rtt) < MIN_RTT_SAMPLES:
            return None
        return float(np.percentile(rtt, 90)) * self.state.clock.rate

    def send_heartbeat(self) -> None:
        """An onboard computer's heartbeat (MAV_TYPE_ONBOARD_CONTROLLER)."""
        beat = Heartbeat(type=MavType.ONBOARD_CONTROLLER,
                         autopilot=MavAutopilot.INVALID, base_mode=0,
                         custom_mode=0, system_status=MavState.ACTIVE)  # fmt: skip
        self.link.send(beat)

    def control_lost(self) -> str | None:
        """``vehicle in MODE`` when the vehicle is out of OFFBOARD, else None."""
        mode = self.state.mode
        return None if mode == "OFFBOARD" else f"vehicle in {mode}"

    def link_lost(self) -> str | None:
        """None: over MAVLink a lost link is telemetry silence (the session's check)."""
        return None

    def rejected(self) -> dict[str, dict[str, int]]:
        """Refused input: the codec's (undecodable) and the state's (unbelievable)."""
        return {
            "decode": dict(sorted(self.link.codec.rejected.items())),
            "input": self.rejections.as_dict(),
        }

    def close(self) -> None:
        """Close the socket and the tlog (its data flushed)."""
        self.link.close()
        if self._tlog is not None:
            self._tlog.close()
