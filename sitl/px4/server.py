"""The vehicle's MAVLink behaviour: what it answers, streams and flies.

`VehicleServer` is pure: it takes decoded messages and vehicle time and
returns the messages to send; the runner moves the bytes. It behaves like
a PX4 quadrotor to ground stations and SDKs (``shared/notes/mavlink.md``
§6): a COMMAND_ACK for every command (UNSUPPORTED for the ones it does not
implement, addressed to the requester), arming and PX4 modes through
`sitl.px4.state_machine`, the parameter protocol, PING and TIMESYNC replies, an
empty mission list, a NAK for every file-transfer request, and the
telemetry streams of `sitl.px4.telemetry`. LOCAL_POSITION_NED is the
vehicle's own estimate when one is given (`sitl.physics.estimate`: the
true state late and noisy), else the true state.

Attitude targets are validated by `sitl.px4.setpoint_bridge`; a rejected one
is counted, answered with a (rate-limited) STATUSTEXT, and never reaches
the controller. An accepted one becomes the legacy Crazyflie setpoint and
is given to the vehicle at once while armed in OFFBOARD. In HOLD and LAND
the emulator's own position controller (`sitl.px4.autopilot`) sends setpoints
at 100 Hz instead.
"""

from __future__ import annotations

import math
import struct
from collections import Counter
from dataclasses import dataclass, field

from protocol.codec import Received
from protocol.enums import (
    MavCmd,
    MavComponent,
    MavMessageId,
    MavParamType,
    MavProtocolCapability,
    MavResult,
    MavSeverity,
)
from protocol.frames import yaw_ned_from_yaw_world
from protocol.messages import (
    AutopilotVersion,
    CommandAck,
    CommandInt,
    CommandLong,
    FileTransferProtocol,
    Message,
    MissionCount,
    MissionRequestList,
    ParamRequestList,
    ParamRequestRead,
    ParamSet,
    ParamValue,
    Ping,
    SetAttitudeTarget,
    StatusText,
    Timesync,
    Unknown,
)
from sitl.firmware.commander import CommanderState, LegacySetpoint
from sitl.physics.estimate import StateEstimate
from sitl.px4 import autopilot, telemetry
from sitl.px4.params import ParamTable
from sitl.px4.setpoint_bridge import AttitudeTarget, SetpointRejected, legacy_setpoint
from sitl.px4.state_machine import (
    FORCE_MAGIC,
    FailsafeConfig,
    Mode,
    StateMachine,
    Verdict,
)
from sitl.px4.thrust_command import VehicleThrust
from sitl.vehicle import Vehicle

CONTROL_PERIOD_S = 0.01
"""The state machine and the HOLD/LAND controller run at 100 Hz."""
STREAM_IDS = {
    int(MavMessageId[name]): name
    for name in (
        "HEARTBEAT", "SYS_STATUS", "ATTITUDE", "ATTITUDE_QUATERNION",
        "LOCAL_POSITION_NED", "ATTITUDE_TARGET", "BATTERY_STATUS",
        "HOME_POSITION", "EXTENDED_SYS_STATE",
    )
}  # fmt: skip
"""Message id -> name of the streams a client can request or re-time."""
CAPABILITIES = int(
    MavProtocolCapability.PARAM_FLOAT
    | MavProtocolCapability.MISSION_INT
    | MavProtocolCapability.COMMAND_INT
    | MavProtocolCapability.SET_ATTITUDE_TARGET
    | MavProtocolCapability.MAVLINK2
)
"""``AUTOPILOT_VERSION.capabilities``: what a ground station may use."""
FTP_NAK, FTP_ERR_FILE_NOT_FOUND = 129, 10
"""MAVFTP opcode and error code (of the FTP payload: not in the dialect)."""
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | 255
"""Reported as PX4 1.15.0 release: the PX4 behaviour this emulates."""


_SNAPSHOT_STREAMS = {
    "HEARTBEAT": telemetry.heartbeat,
    "ATTITUDE_QUATERNION": telemetry.attitude_quaternion,
    "ATTITUDE": telemetry.attitude,
    "LOCAL_POSITION_NED": telemetry.local_position,
    "EXTENDED_SYS_STATE": telemetry.extended_sys_state,
}
"""Streams built from the vehicle snapshot alone."""


@dataclass(frozen=True)
class ServerConfig:
    """Identity and failsafe settings of the emulated vehicle."""

    system_id: int = 1
    component_id: int = MavComponent.AUTOPILOT
    mocap_component_id: int = MavComponent.VISUAL_INERTIAL_ODOMETRY
    """The motion-capture source's component."""
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)


@dataclass(frozen=True)
class Outgoing:
    """A message to send, and whether it comes from the mocap component."""

    message: Message
    from_mocap: bool = False


class VehicleServer:
    """Answers, control and telemetry of one emulated vehicle."""

    def __init__(
        self,
        vehicle: Vehicle,
        config: ServerConfig = ServerConfig(),
        estimate: StateEstimate | None = None,
    ):
        """Serve ``vehicle``; LOCAL_POSITION_NED from ``estimate`` if given."""
        self.vehicle = vehicle
        self.config = config
        self.estimate = estimate
        self.sm = StateMachine(config.failsafe)
        self.params = ParamTable(
            vehicle.profile,
            config.failsafe,
            lambda: VehicleThrust.of(vehicle).hover_command(),
        )
        self.rejected: Counter[str] = Counter()
        self.intervals = dict(telemetry.DEFAULT_INTERVALS_S)
        self._next_due = {name: 0.0 for name in self.intervals}
        self._next_control = 0.0
        self._text_t: dict[str, float] = {}
        self._text_id = 0
        self._target: SetAttitudeTarget | None = None
        self._hold = tuple(vehicle.position_world)
        self._hold_yaw = vehicle.euler_world()[2]
        self._home = tuple(vehicle.position_world)
        self._mode_seen = self.sm.mode
        vehicle.set_motors_enabled(False)

    # ---- incoming ----------------------------------------------------------

    def handle(self, rx: Received, now: float) -> list[Outgoing]:
        """Answer one received message at vehicle time ``now``."""
        if rx.src_system == self.config.system_id:
            self.rejected["own_system"] += 1  # our own traffic echoed, or a spoof
            return []
        msg = rx.message
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.config.system_id):
            self.rejected["other_system"] += 1
            return []
        if isinstance(msg, Unknown):
            self.rejected["unknown_message"] += 1
            return []
        handler = self._HANDLERS.get(type(msg))
        return handler(self, rx, now) if handler else []

    def _set_attitude_target(self, rx: Received, now: float) -> list[Outgoing]:
        msg: SetAttitudeTarget = rx.message  # type: ignore[assignment]
        target = AttitudeTarget(msg.q_ned_frd, msg.rates_frd, msg.thrust, msg.type_mask)
        yaw_ned = yaw_ned_from_yaw_world(self.vehicle.euler_world()[2])
        try:
            packet = legacy_setpoint(target, yaw_ned)
        except SetpointRejected as exc:
            self.rejected["setpoint"] += 1
            return self._text(now, "setpoint", f"setpoint rejected: {exc}")
        self.sm.on_setpoint(now)
        self._target = msg
        if self.sm.armed and self.sm.mode is Mode.OFFBOARD:
            self.vehicle.set_setpoint(packet)
        return []

    def _command(self, rx: Received, now: float) -> list[Outgoing]:
        msg: CommandLong | CommandInt = rx.message  # type: ignore[assignment]
        problem = _command_problem(msg)
        if problem:
            self.rejected["bad_command"] += 1
            result, extra = MavResult.DENIED, self._text(now, "bad_command", problem)
        else:
            result, extra = self._run_command(msg, now)
        self._apply_changes()
        ack = CommandAck(
            command=msg.command, result=int(result),
            target_system=rx.src_system, target_component=rx.src_component,
        )  # fmt: skip
        return [Outgoing(ack), *extra]

    def _run_command(
        self, msg: CommandLong | CommandInt, now: float
    ) -> tuple[MavResult, list[Outgoing]]:
        c = msg.command
        if c == MavCmd.COMPONENT_ARM_DISARM:
            return self._arm(msg.param1 >= 0.5, msg.param2 == FORCE_MAGIC, now)
        if c == MavCmd.DO_SET_MODE:
            mode = telemetry.mode_from_px4(int(msg.param2), int(msg.param3))
            return self._verdict(self.sm.request_mode(now, mode), now)
        if c == MavCmd.NAV_LAND:
            if not self.sm.armed:
                text = self._text(now, "land", "land refused: disarmed")
                return MavResult.DENIED, text
            return self._verdict(self.sm.request_mode(now, Mode.LAND), now)
        if c in (MavCmd.REQUEST_MESSAGE, MavCmd.GET_HOME_POSITION):
            home = c == MavCmd.GET_HOME_POSITION
            msg_id = MavMessageId.HOME_POSITION if home else int(msg.param1)
            reply = self._one_message(msg_id, now)
            return (MavResult.ACCEPTED, [reply]) if reply else (MavResult.DENIED, [])
        if c == MavCmd.REQUEST_AUTOPILOT_CAPABILITIES:
            version = self._one_message(MavMessageId.AUTOPILOT_VERSION, now)
            return MavResult.ACCEPTED, [version]
        if c == MavCmd.SET_MESSAGE_INTERVAL:
            return self._set_interval(int(msg.param1), msg.param2), []
        return MavResult.UNSUPPORTED, []

    def _verdict(
        self, verdict: Verdict, now: float
    ) -> tuple[MavResult, list[Outgoing]]:
        extra = self._text(now, "command", verdict.reason) if verdict.reason else []
        return verdict.result, extra

    def _arm(
        self, arm: bool, force: bool, now: float
    ) -> tuple[MavResult, list[Outgoing]]:
        v = self.vehicle
        if not arm:
            return self._verdict(self.sm.request_disarm(now, v.landed, force), now)
        blocked = ""
        if v.crashed:
            blocked = "vehicle crashed"
        elif v.commander_state in (CommanderState.LOCKED, CommanderState.TUMBLED):
            blocked = f"motors {v.commander_state.name.lower()} (reboot needed)"
        return self._verdict(self.sm.request_arm(now, v.landed, blocked, force), now)

    def _set_interval(self, msg_id: int, interval_us: float) -> MavResult:
        name = STREAM_IDS.get(msg_id)
        if name is None:
            return MavResult.DENIED
        if interval_us == 0:
            self.intervals[name] = telemetry.DEFAULT_INTERVALS_S[name]
        elif interval_us < 0:
            self.intervals[name] = float("inf")
        else:
            self.intervals[name] = interval_us * 1e-6
        self._next_due[name] = 0.0
        return MavResult.ACCEPTED

    def _param_list(self, rx: Received, now: float) -> list[Outgoing]:
        values = self.params.values()  # one reading: the hover is live
        return [self._param_value(name, values) for name in values]

    def _param_read(self, rx: Received, now: float) -> list[Outgoing]:
        msg: ParamRequestRead = rx.message  # type: ignore[assignment]
        names = list(self.params.values())
        name = msg.param_id if msg.param_index < 0 else None
        if name is None and 0 <= msg.param_index < len(names):
            name = names[msg.param_index]
        return [self._param_value(name)] if name in names else []

    def _param_set(self, rx: Received, now: float) -> list[Outgoing]:
        msg: ParamSet = rx.message  # type: ignore[assignment]
        if msg.param_id not in self.params.values():
            return self._text(now, "param", f"unknown parameter {msg.param_id}")
        if not math.isfinite(msg.param_value):
            self.rejected["bad_param"] += 1
            text = f"{msg.param_id} = {msg.param_value}: expected a finite value"
            return [self._param_value(msg.param_id), *self._text(now, "param", text)]
        out = []
        if self.params.set(msg.param_id, msg.param_value):
            self.sm.config = self.params.failsafe
        else:
            out = self._text(now, "param", f"parameter {msg.param_id} is read-only")
        return [self._param_value(msg.param_id), *out]

    def _param_value(self, name: str, values: dict | None = None) -> Outgoing:
        values = self.params.values() if values is None else values
        names = list(values)
        return Outgoing(
            ParamValue(
                param_id=name, param_value=values[name], param_type=MavParamType.REAL32,
                param_count=len(names), param_index=names.index(name),
            )
        )  # fmt: skip

    def _ping(self, rx: Received, now: float) -> list[Outgoing]:
        msg: Ping = rx.message  # type: ignore[assignment]
        if msg.target_system != 0:
            return []  # a reply to someone's ping, not a request
        reply = Ping(
            time_usec=msg.time_usec, seq=msg.seq,
            target_system=rx.src_system, target_component=rx.src_component,
        )  # fmt: skip
        return [Outgoing(reply)]

    def _timesync(self, rx: Received, now: float) -> list[Outgoing]:
        msg: Timesync = rx.message  # type: ignore[assignment]
        if msg.tc1 != 0:
            return []
        return [Outgoing(Timesync(tc1=int(now * 1e9), ts1=msg.ts1))]

    def _mission_list(self, rx: Received, now: float) -> list[Outgoing]:
        msg: MissionRequestList = rx.message  # type: ignore[assignment]
        count = MissionCount(
            target_system=rx.src_system, target_component=rx.src_component,
            count=0, mission_type=msg.mission_type,
        )  # fmt: skip
        return [Outgoing(count)]

    def _ftp(self, rx: Received, now: float) -> list[Outgoing]:
        """NAK every MAVFTP request (FileNotFound) so clients fall back at once."""
        msg: FileTransferProtocol = rx.message  # type: ignore[assignment]
        payload = msg.payload.ljust(12, b"\0")
        seq, session, opcode = struct.unpack_from("<HBB", payload)
        header = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, FTP_NAK, 1,
                             opcode, 0, 0, 0)  # fmt: skip
        body = (header + bytes([FTP_ERR_FILE_NOT_FOUND])).ljust(251, b"\0")
        nak = FileTransferProtocol(
            target_network=0, target_system=rx.src_system,
            target_component=rx.src_component, payload=body,
        )  # fmt: skip
        return [Outgoing(nak)]

    _HANDLERS = {
        SetAttitudeTarget: _set_attitude_target,
        CommandLong: _command,
        CommandInt: _command,
        ParamRequestList: _param_list,
        ParamRequestRead: _param_read,
        ParamSet: _param_set,
        Ping: _ping,
        Timesync: _timesync,
        MissionRequestList: _mission_list,
        FileTransferProtocol: _ftp,
    }

    def status_text(self, now: float, key: str, text: str) -> list[Outgoing]:
        """A STATUSTEXT from outside the server (e.g. a rejection report)."""
        return self._text(now, key, text)

    def _text(self, now: float, key: str, text: str) -> list[Outgoing]:
        """A STATUSTEXT, at most one per ``key`` per second of vehicle time.

        Texts longer than 50 characters go out in MAVLink 2 chunks: the same
        ``id``, ``chunk_seq`` counting up, as ground stations reassemble them.
        """
        if now - self._text_t.get(key, -1e9) < 1.0:
            return []
        self._text_t[key] = now
        self._text_id = self._text_id % 65535 + 1
        chunks = [text[i : i + 50] for i in range(0, len(text), 50)] or [""]
        multi = len(chunks) > 1
        return [
            Outgoing(StatusText(severity=MavSeverity.WARNING, text=chunk,
                                id=self._text_id if multi else 0, chunk_seq=k))
            for k, chunk in enumerate(chunks)
        ]  # fmt: skip

    # ---- control -----------------------------------------------------------

    def control(self, now: float) -> None:
        """The 100 Hz tick: state machine timeouts, motors, HOLD/LAND setpoints."""
        v = self.vehicle
        self._next_control = now + CONTROL_PERIOD_S
        self._apply_changes()
        self.sm.update(now, v.landed)
        self._apply_changes()
        if self.sm.armed and self.sm.mode in (Mode.HOLD, Mode.LAND):
            v.set_setpoint(self._autopilot_setpoint())

    def control_due(self, now: float) -> bool:
        """True when the 100 Hz control tick is due."""
        return now + 1e-9 >= self._next_control

    def _apply_changes(self) -> None:
        """Follow the state machine: motors on arming, hold point on a new mode."""
        v = self.vehicle
        if self.sm.armed != v.motors_enabled:
            v.set_motors_enabled(self.sm.armed)
            if self.sm.armed:  # a zero-thrust packet releases the thrust lock,
                v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))  # as a client does
        if self.sm.mode is not self._mode_seen:
            self._mode_seen = self.sm.mode
            self._hold = tuple(v.position_world)
            self._hold_yaw = v.euler_world()[2]

    def _autopilot_setpoint(self) -> LegacySetpoint:
        v = self.vehicle
        if v.landed and (self.sm.mode is Mode.LAND or self._hold[2] <= 0.02):
            return LegacySetpoint(0.0, 0.0, 0.0, 0)  # idle on the ground
        pos, vel = v.position_world, v.velocity_world
        if self.sm.mode is Mode.LAND:
            target, target_vel = autopilot.land_target(self._hold, pos)
        else:
            target, target_vel = self._hold, (0.0, 0.0, 0.0)
        return autopilot.setpoint_toward(
            v.profile, pos, vel, v.euler_world()[2], target, target_vel,
            self._hold_yaw, VehicleThrust.of(v).command_for,
        )  # fmt: skip

    # ---- telemetry ---------------------------------------------------------

    def snapshot(self, now: float) -> telemetry.Snapshot:
        """The vehicle's state for telemetry."""
        v = self.vehicle
        return telemetry.Snapshot(
            t=now, position_world=v.position_world, velocity_world=v.velocity_world,
            q_world_flu=v.q_world_body_reported, omega_flu=v.omega_body_reported,
            landed=v.landed,
            armed=self.sm.armed, mode=self.sm.mode, failsafe=bool(self.sm.failsafe),
            **v.battery_telemetry(),
        )  # fmt: skip

    def _one_message(self, msg_id: int, now: float) -> Outgoing | None:
        s = self.snapshot(now)
        if msg_id == MavMessageId.AUTOPILOT_VERSION:
            version = AutopilotVersion(
                capabilities=CAPABILITIES,
                flight_sw_version=FLIGHT_SW_VERSION,
                uid=self.config.system_id,
            )
            return Outgoing(version)
        name = STREAM_IDS.get(msg_id)
        message = self._stream(name, s) if name else None
        return Outgoing(message) if message is not None else None

    def _stream(self, name: str, s: telemetry.Snapshot) -> Message | None:
        if name == "ATTITUDE_TARGET":
            t = self._target
            if t is None:
                return None
            return telemetry.attitude_target(s.t, t.q_ned_frd, t.thrust, t.type_mask)
        if name == "SYS_STATUS":
            return telemetry.sys_status(s, armable=self._armable())
        if name == "BATTERY_STATUS":
            return telemetry.battery_status(s)
        if name == "HOME_POSITION":
            return telemetry.home_position(self._home)
        if name == "LOCAL_POSITION_NED" and self.estimate is not None:
            return telemetry.estimated_position(self.estimate.at(s.t))
        return _SNAPSHOT_STREAMS[name](s)

    def _armable(self) -> bool:
        v = self.vehicle
        locked = v.commander_state in (CommanderState.LOCKED, CommanderState.TUMBLED)
        return v.landed and not v.crashed and not locked

    def telemetry_due(self, now: float) -> list[Outgoing]:
        """The stream messages due at ``now`` (each at its own interval)."""
        due = [n for n, t in self._next_due.items() if t <= now + 1e-9]
        if not due:
            return []
        s = self.snapshot(now)
        out = []
        for name in due:
            self._next_due[name] = max(self._next_due[name] + self.intervals[name], now)
            msg = self._stream(name, s)
            if msg is not None:
                out.append(Outgoing(msg))
        return out

    def next_event(self) -> float:
        """Vehicle time of the next telemetry message or control tick."""
        return min(min(self._next_due.values()), self._next_control)

    def mocap_message(self, t_sample: float, position_world) -> Outgoing:
        """A motion-capture sample, from the mocap component."""
        return Outgoing(telemetry.mocap_odometry(t_sample, position_world), True)

    def take_events(self) -> list[str]:
        """State changes to log (armed, mode, failsafe), oldest first."""
        return self.sm.take_events()


_COMMAND_PARAMS = {
    MavCmd.COMPONENT_ARM_DISARM: ((1, 0, 1),),
    MavCmd.DO_SET_MODE: ((1, 0, 255), (2, 0, 255), (3, 0, 255)),
    MavCmd.REQUEST_MESSAGE: ((1, 0, 2**24 - 1),),
    MavCmd.SET_MESSAGE_INTERVAL: ((1, 0, 2**24 - 1), (2, -1, math.inf)),
}
"""Per implemented command: (param index, lowest, highest) of what it uses."""


def _command_problem(msg: CommandLong | CommandInt) -> str | None:
    """Why a command's parameters are unusable (NaN, inf, out of range), or None.

    Arming takes param1 rounded to 0 or 1, as PX4 does; the mode and message
    ids must be whole numbers in their wire ranges, so nothing non-finite
    ever reaches ``int()`` or a stream interval.
    """
    for index, low, high in _COMMAND_PARAMS.get(msg.command, ()):
        value = getattr(msg, f"param{index}")
        if msg.command == MavCmd.COMPONENT_ARM_DISARM and math.isfinite(value):
            value = round(value)
        if not math.isfinite(value) or not low <= value <= high:
            return (
                f"command {msg.command} param{index} = {value}: expected {low}..{high}"
            )
    return None
