"""What the guidance process knows of the vehicle, from its telemetry.

Pure bookkeeping over decoded MAVLink (``protocol``): the vehicle's
heartbeat (armed, PX4 mode), landed state, attitude (yaw), its own
position estimate, motion-capture fixes (ODOMETRY with the MOCAP
estimator type), command acknowledgements and status texts. Frames are
converted once, here: MAVLink NED/FRD in, world (z up) out. Times are
vehicle seconds since boot, from the messages' own stamps, and `clock`
follows them (`offboard.vehicle_clock`).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from offboard.vehicle_clock import VehicleClockEstimate
from protocol.codec import Received
from protocol.frames import world_from_ned, yaw_world_from_yaw_ned
from protocol.messages import (
    Attitude,
    AttitudeQuaternion,
    CommandAck,
    ExtendedSysState,
    Heartbeat,
    LocalPositionNed,
    Odometry,
    StatusText,
)
from protocol.modes import BaseMode, LandedState, mode_name

ESTIMATOR_MOCAP = 6
AUTOPILOT_COMPONENT = 1


@dataclass(frozen=True)
class MocapFix:
    """One motion-capture position: sample time (vehicle s), world position (m)."""

    t: float
    position_world: np.ndarray


class VehicleState:
    """The latest of everything one vehicle (``system_id``) reports."""

    def __init__(self, system_id: int | None = None):
        self.system_id = system_id
        self.clock = VehicleClockEstimate()
        self.armed = False
        self.mode = ""
        self.system_status = 0
        self.landed: bool | None = None
        self.yaw_world: float | None = None
        self.q_ned_frd: np.ndarray | None = None
        self.position_world: np.ndarray | None = None
        self.velocity_world: np.ndarray | None = None
        self.last_heartbeat_wall: float | None = None
        self.last_telemetry_t: float | None = None
        self.fixes: deque[MocapFix] = deque()
        self.acks: deque[CommandAck] = deque()
        self.texts: deque[str] = deque(maxlen=50)

    def accept(self, rx: Received, wall: float) -> None:
        """Take one received message (others' traffic is ignored)."""
        if self.system_id is None and isinstance(rx.message, Heartbeat):
            if rx.src_component == AUTOPILOT_COMPONENT and rx.message.type != 6:
                self.system_id = rx.src_system  # the first vehicle heard (not a GCS)
        if rx.src_system != self.system_id:
            return
        handler = self._HANDLERS.get(type(rx.message))
        if handler is not None:
            handler(self, rx, wall)

    def _stamp(self, t: float) -> None:
        self.clock.observe(t)
        self.last_telemetry_t = t

    def _heartbeat(self, rx: Received, wall: float) -> None:
        if rx.src_component != AUTOPILOT_COMPONENT:
            return
        hb: Heartbeat = rx.message  # type: ignore[assignment]
        self.armed = bool(hb.base_mode & BaseMode.SAFETY_ARMED)
        try:
            self.mode = mode_name(hb.custom_mode)
        except ValueError:
            self.mode = f"custom {hb.custom_mode}"
        self.system_status = hb.system_status
        self.last_heartbeat_wall = wall

    def _attitude(self, rx: Received, wall: float) -> None:
        msg: Attitude = rx.message  # type: ignore[assignment]
        self.yaw_world = yaw_world_from_yaw_ned(msg.yaw)
        self._stamp(msg.time_boot_ms * 1e-3)

    def _attitude_q(self, rx: Received, wall: float) -> None:
        msg: AttitudeQuaternion = rx.message  # type: ignore[assignment]
        self.q_ned_frd = np.array(msg.q_ned_frd, dtype=float)
        self._stamp(msg.time_boot_ms * 1e-3)

    def _local_position(self, rx: Received, wall: float) -> None:
        msg: LocalPositionNed = rx.message  # type: ignore[assignment]
        self.position_world = world_from_ned(np.array(msg.pos_ned))
        self.velocity_world = world_from_ned(np.array(msg.vel_ned))
        self._stamp(msg.time_boot_ms * 1e-3)

    def _odometry(self, rx: Received, wall: float) -> None:
        msg: Odometry = rx.message  # type: ignore[assignment]
        if msg.estimator_type != ESTIMATOR_MOCAP:
            return
        pos = np.array(msg.pos_ned, dtype=float)
        if np.all(np.isfinite(pos)):
            self.fixes.append(MocapFix(msg.time_usec * 1e-6, world_from_ned(pos)))

    def _extended(self, rx: Received, wall: float) -> None:
        msg: ExtendedSysState = rx.message  # type: ignore[assignment]
        if msg.landed_state in (LandedState.ON_GROUND, LandedState.IN_AIR):
            self.landed = msg.landed_state == LandedState.ON_GROUND

    def _ack(self, rx: Received, wall: float) -> None:
        self.acks.append(rx.message)  # type: ignore[arg-type]

    def _text(self, rx: Received, wall: float) -> None:
        self.texts.append(rx.message.text)  # type: ignore[union-attr]

    _HANDLERS = {
        Heartbeat: _heartbeat,
        Attitude: _attitude,
        AttitudeQuaternion: _attitude_q,
        LocalPositionNed: _local_position,
        Odometry: _odometry,
        ExtendedSysState: _extended,
        CommandAck: _ack,
        StatusText: _text,
    }

    def take_fixes(self) -> list[MocapFix]:
        """Motion-capture fixes received since the last call, oldest first."""
        out = list(self.fixes)
        self.fixes.clear()
        return out

    def take_ack(self, command: int) -> CommandAck | None:
        """The oldest unread ACK for ``command``, if any."""
        for ack in list(self.acks):
            if ack.command == command:
                self.acks.remove(ack)
                return ack
        return None
