"""What the guidance process knows of the vehicle, from its telemetry.

Pure bookkeeping over decoded MAVLink (``protocol``): the vehicle's
heartbeat (armed, PX4 mode), landed state, battery voltage, attitude (yaw), its own
position estimate, position fixes of every stream (motion capture as
ODOMETRY with the MOCAP estimator type, the vehicle's own estimate as
LOCAL_POSITION_NED or ODOMETRY of another estimator), kept and chosen
among by `offboard.flight.position_source`, parameter values, command
acknowledgements and status texts. Frames are
converted once, here: MAVLink NED/FRD in, world (z up) out. Times are
vehicle seconds since boot, from the messages' own stamps, and `clock`
follows them (`offboard.flight.link.vehicle_clock`).

Nothing a datagram says is believed blindly: messages of other systems,
non-finite or out-of-range fields, a quaternion that is not a unit one,
time stamps more than ``MAX_STAMP_JUMP_S`` before the newest one or
further ahead of it than the wall time since allows (they would throw the
clock, and every deadline with it, off; judged against the newest stamp,
not the extrapolated clock, so a clock estimate gone wrong cannot lock
out the real telemetry for good) and repeated
ODOMETRY fixes are dropped and counted in ``rejections``
(`offboard.flight.link.rejections`); nothing of the state changes. A vehicle that
reboots mid-session therefore goes silent to the runner (telemetry lost).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_clock import VehicleClockEstimate
from offboard.flight.position_source import (
    LOCAL_POSITION_STREAM,
    PositionFix,
    PositionFixes,
    odometry_stream,
)
from protocol.codec import Received
from protocol.enums import MavComponent, MavType
from protocol.frames import world_from_ned, yaw_world_from_yaw_ned
from protocol.messages import (
    Attitude,
    AttitudeQuaternion,
    CommandAck,
    ExtendedSysState,
    Heartbeat,
    LocalPositionNed,
    Odometry,
    ParamValue,
    StatusText,
    SysStatus,
)
from protocol.modes import BaseMode, LandedState, mode_name

MAX_STAMP_JUMP_S = 2.0
"""Largest believable step of a telemetry stamp from the newest one, s, beyond
what the wall time since then allows (see `VehicleState._believable`)."""
MAX_CLOCK_RATE = 10.0
"""Vehicle s per wall s a stamp may have advanced by at most (the SITL runs at
up to a few times real time)."""
MAX_POSITION_M = 1000.0
"""Largest believable position coordinate, m (anything further is corrupt)."""
MAX_SPEED_M_S = 100.0
"""Largest believable velocity component, m/s."""
MAX_BATTERY_V = 60.0
"""Largest believable battery voltage, V (a 14S pack is 58.8 V full)."""
IDENTIFY_AFTER = 20
"""Telemetry messages (besides a heartbeat) a system must send to be taken
for the vehicle (0.2 s of a PX4 stream)."""
MAX_QUEUED = 256
"""ACKs kept between two reads at most (a flood cannot grow memory)."""
MAX_PARAMS = 64
"""Parameter values kept at most (only the ones asked for matter)."""


class VehicleState:
    """The latest of everything one vehicle (``system_id``) reports.

    Args:
        system_id: the vehicle's, or None for the first autopilot that streams.
        rejections: where refused input is counted.
        positions: the position fixes and the choice of stream
            (`offboard.flight.position_source`); None: motion capture.
    """

    def __init__(
        self,
        system_id: int | None = None,
        rejections: Rejections | None = None,
        positions: PositionFixes | None = None,
    ):
        self.system_id = system_id
        self.rejections = rejections or Rejections()
        self.positions = positions or PositionFixes()
        self.clock = VehicleClockEstimate()
        self.armed = False
        self.mode = ""
        self.system_status = 0
        self.landed: bool | None = None
        self.yaw_world: float | None = None
        self.q_ned_frd: np.ndarray | None = None
        self.position_world: np.ndarray | None = None
        self.velocity_world: np.ndarray | None = None
        self.battery_v: float | None = None
        """The battery's voltage as last reported, V (None: not yet, or unknown)."""
        self.battery_t: float | None = None
        """When ``battery_v`` was heard, vehicle s (SYS_STATUS carries no stamp)."""
        self.last_heartbeat_wall: float | None = None
        self.last_telemetry_t: float | None = None
        self.acks: deque[CommandAck] = deque(maxlen=MAX_QUEUED)
        self.texts: deque[str] = deque(maxlen=50)
        self.params: dict[str, float] = {}
        """Parameter values heard (PARAM_VALUE), by name."""
        self._newest_stamp: tuple[float, float] | None = None  # (wall s, vehicle s)
        self._rx_wall = 0.0
        self._candidates: dict[int, list] = {}  # sysid: [heartbeat?, telemetry]

    def accept(self, rx: Received, wall: float) -> None:
        """Take one received message (others' traffic is ignored)."""
        self._rx_wall = wall
        if self.system_id is None:
            self._identify(rx)
        handler = self._HANDLERS.get(type(rx.message))
        if rx.src_system != self.system_id:
            if handler is not None and self.system_id is not None:
                self._reject(rx, "wrong_sysid", f"system {rx.src_system}")
            return
        if handler is not None:
            handler(self, rx, wall)

    def _identify(self, rx: Received) -> None:
        """Pick the vehicle: the first autopilot that streams.

        A system is taken once it has sent an autopilot heartbeat (not a
        GCS's) and ``IDENTIFY_AFTER`` telemetry messages, so that a stray
        frame of another system (a fuzzer, a second vehicle's odd frame)
        cannot take the vehicle's place; with ``--sysid`` this is skipped.
        """
        seen = self._candidates.setdefault(rx.src_system, [False, 0])
        msg = rx.message
        if isinstance(msg, Heartbeat):
            seen[0] |= (
                rx.src_component == MavComponent.AUTOPILOT and msg.type != MavType.GCS
            )
        elif isinstance(msg, Attitude | AttitudeQuaternion | LocalPositionNed):
            seen[1] += 1
        if seen[0] and seen[1] >= IDENTIFY_AFTER:
            self.system_id = rx.src_system
            self._candidates.clear()

    def _reject(self, rx: Received, kind: str, detail: str) -> None:
        name = rx.message.mavlink_name  # type: ignore[union-attr]
        self.rejections.reject(f"{kind}:{name}", detail)

    def _believable(self, rx: Received, t: float, *values: float) -> bool:
        """Finite fields and a stamp near the vehicle clock, else counted."""
        if not all(math.isfinite(v) for v in values):
            self._reject(rx, "non_finite", f"fields {values}")
            return False
        newest = self._newest_stamp
        if newest is not None:
            elapsed = max(0.0, self._rx_wall - newest[0])
            ahead = MAX_STAMP_JUMP_S + MAX_CLOCK_RATE * elapsed
            if not newest[1] - MAX_STAMP_JUMP_S <= t <= newest[1] + ahead:
                why = f"stamp {t:.3f} s, newest {newest[1]:.3f} s"
                self._reject(rx, "time_jump", why)
                return False
        return True

    def _stamp(self, t: float) -> None:
        self.clock.observe(t)
        self.last_telemetry_t = max(t, self.last_telemetry_t or t)
        if self._newest_stamp is None or t >= self._newest_stamp[1]:
            self._newest_stamp = (self._rx_wall, t)

    def _heartbeat(self, rx: Received, wall: float) -> None:
        if rx.src_component != MavComponent.AUTOPILOT:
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
        t = msg.time_boot_ms * 1e-3
        if not self._believable(rx, t, msg.roll, msg.pitch, msg.yaw):
            return
        if max(abs(msg.roll), abs(msg.pitch), abs(msg.yaw)) > 2 * math.pi:
            self._reject(rx, "out_of_range", f"angles {msg.roll, msg.pitch, msg.yaw}")
            return
        self.yaw_world = yaw_world_from_yaw_ned(msg.yaw)
        self._stamp(t)

    def _attitude_q(self, rx: Received, wall: float) -> None:
        msg: AttitudeQuaternion = rx.message  # type: ignore[assignment]
        t = msg.time_boot_ms * 1e-3
        if not self._believable(rx, t, *msg.q_ned_frd):
            return
        q = np.array(msg.q_ned_frd, dtype=float)
        if abs(np.linalg.norm(q) - 1.0) > 1e-2:
            self._reject(rx, "out_of_range", f"|q| = {np.linalg.norm(q):.4g}")
            return
        self.q_ned_frd = q
        self._stamp(t)

    def _local_position(self, rx: Received, wall: float) -> None:
        msg: LocalPositionNed = rx.message  # type: ignore[assignment]
        t = msg.time_boot_ms * 1e-3
        if not self._believable(rx, t, *msg.pos_ned, *msg.vel_ned):
            return
        pos, vel = np.array(msg.pos_ned, dtype=float), np.array(msg.vel_ned, float)
        if np.abs(pos).max() > MAX_POSITION_M or np.abs(vel).max() > MAX_SPEED_M_S:
            self._reject(rx, "out_of_range", f"pos {pos.tolist()} vel {vel.tolist()}")
            return
        self.position_world = world_from_ned(pos)
        self.velocity_world = world_from_ned(vel)
        self._stamp(t)
        self.positions.offer(self._fix(t, pos, LOCAL_POSITION_STREAM))

    def _fix(self, t: float, pos_ned: np.ndarray, stream: str) -> PositionFix:
        """A position fix of ``stream`` sampled at ``t``, received now."""
        received = self.clock.now() if self.clock.synced else t
        return PositionFix(t, world_from_ned(pos_ned), stream, received)

    def _odometry(self, rx: Received, wall: float) -> None:
        msg: Odometry = rx.message  # type: ignore[assignment]
        t = msg.time_usec * 1e-6
        if not self._believable(rx, t, *msg.pos_ned):
            return
        pos = np.array(msg.pos_ned, dtype=float)
        if np.abs(pos).max() > MAX_POSITION_M:
            self._reject(rx, "out_of_range", f"pos {pos.tolist()}")
            return
        stream = odometry_stream(msg.estimator_type)
        if not self.positions.offer(self._fix(t, pos, stream)):
            last = self.positions.history(stream)[-1].t
            self._reject(rx, "old_fix", f"stamp {t:.6f} s after {last} s")

    def _extended(self, rx: Received, wall: float) -> None:
        msg: ExtendedSysState = rx.message  # type: ignore[assignment]
        if msg.landed_state in (LandedState.ON_GROUND, LandedState.IN_AIR):
            self.landed = msg.landed_state == LandedState.ON_GROUND

    def _sys_status(self, rx: Received, wall: float) -> None:
        v = rx.message.voltage_battery_v  # type: ignore[union-attr]
        if math.isnan(v):  # the vehicle does not know its voltage
            return
        if not 0.0 < v <= MAX_BATTERY_V:
            self._reject(rx, "out_of_range", f"voltage_battery {v} V")
            return
        self.battery_v = float(v)
        clock = self.clock
        self.battery_t = clock.now() if clock.synced else self.last_telemetry_t

    def _ack(self, rx: Received, wall: float) -> None:
        self.acks.append(rx.message)  # type: ignore[arg-type]

    def _text(self, rx: Received, wall: float) -> None:
        self.texts.append(rx.message.text)  # type: ignore[union-attr]

    def _param(self, rx: Received, wall: float) -> None:
        msg: ParamValue = rx.message  # type: ignore[assignment]
        if rx.src_component != MavComponent.AUTOPILOT:
            return
        if not math.isfinite(msg.param_value):
            self._reject(rx, "non_finite", f"{msg.param_id} = {msg.param_value}")
            return
        if msg.param_id in self.params or len(self.params) < MAX_PARAMS:
            self.params[msg.param_id] = float(msg.param_value)

    _HANDLERS = {
        Heartbeat: _heartbeat,
        Attitude: _attitude,
        AttitudeQuaternion: _attitude_q,
        LocalPositionNed: _local_position,
        Odometry: _odometry,
        ExtendedSysState: _extended,
        SysStatus: _sys_status,
        CommandAck: _ack,
        StatusText: _text,
        ParamValue: _param,
    }

    @property
    def fixes(self) -> deque[PositionFix]:
        """The chosen stream's fixes not yet taken (`take_fixes`)."""
        return self.positions.pending

    def take_fixes(self) -> list[PositionFix]:
        """The chosen position stream's fixes since the last call, oldest first."""
        return self.positions.take()

    def take_ack(self, command: int) -> CommandAck | None:
        """The oldest unread ACK for ``command``, if any."""
        for ack in list(self.acks):
            if ack.command == command:
                self.acks.remove(ack)
                return ack
        return None
