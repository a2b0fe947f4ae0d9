"""The MAVLink message subset both processes speak, as frozen dataclasses.

One class per message, named after it (``SET_ATTITUDE_TARGET`` ->
``SetAttitudeTarget``), keyword-only. Conventions:

- **Names** are MAVLink's, except that vectors and quaternions that live in a
  frame become tuples named ``<quantity>_<frame>`` (``pos_ned``,
  ``vel_ned``, ``rates_frd``, ``q_ned_frd``), and fields converted to another
  unit carry that unit as a suffix (``voltage_battery_v``).
- **Units** are SI (m, m/s, rad, rad/s, V, A, J, C, °C), percentages are
  floats in percent, geodetic latitude/longitude are degrees. Unit
  conversions happen here and only here (``to_wire`` / ``from_wire``).
  Integer times keep MAVLink's integer units for exactness (``time_boot_ms``
  [ms], ``time_usec`` [µs], TIMESYNC ``tc1``/``ts1`` [ns]).
- **Frames**: MAVLink is NED (x north, y east, z down) and body FRD
  (x forward, y right, z down). Quaternions are ``[w, x, y, z]``;
  ``q_ned_frd`` rotates FRD body vectors into NED.
- **Unknown values**: MAVLink's integer "not sent" sentinels (``UINT16_MAX``
  mV, ``-1`` cA, ...) become NaN after conversion and NaN goes back to the
  sentinel. Other NaN/inf values are carried as they are: validating them
  belongs to the receiver.

``to_wire()`` gives the fields under their pymavlink names and wire units
(``str`` as ASCII ``bytes``); ``from_wire(fields)`` builds the dataclass from
a decoded pymavlink message's fields. ``protocol.codec`` does the bytes.
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, ClassVar, Self

from protocol.errors import ProtocolError

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Wire = dict[str, Any]

_NAN_COV21 = (math.nan,) + (0.0,) * 20
_ZERO3 = (0.0, 0.0, 0.0)
_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_IDENTITY_Q = (1.0, 0.0, 0.0, 0.0)


def _spec(**sizes: int) -> Mapping[str, int]:
    return MappingProxyType(sizes)


@dataclass(frozen=True)
class _Scale:
    """An integer wire unit: SI value = raw * num / den; ``unknown`` <-> NaN."""

    num: int
    den: int
    unknown: int | None = None

    def si(self, raw: int) -> float:
        """Convert a raw wire integer to SI (NaN for the sentinel)."""
        if self.unknown is not None and raw == self.unknown:
            return math.nan
        return raw * self.num / self.den

    def raw(self, value: float, name: str) -> int:
        """Convert an SI value to the raw wire integer (sentinel for NaN)."""
        if math.isnan(value) and self.unknown is not None:
            return self.unknown
        if not math.isfinite(value):
            raise ProtocolError(f"{name} = {value}: expected a finite number")
        return round(value * self.den / self.num)


_MV = _Scale(1, 1000, 65535)  # mV -> V, UINT16_MAX unknown
_MV_EXT = _Scale(1, 1000, 0)  # mV -> V, 0 unused (BATTERY_STATUS.voltages_ext)
_CA = _Scale(1, 100, -1)  # cA -> A, -1 unknown
_PERCENT = _Scale(1, 1, -1)  # % -> %, -1 unknown
_DECI_PERCENT = _Scale(1, 10)  # d% -> %
_CENTI_PERCENT = _Scale(1, 100)  # c% -> %
_CDEGC = _Scale(1, 100, 32767)  # cdegC -> °C, INT16_MAX unknown
_MAH = _Scale(36, 10, -1)  # mAh -> C, -1 unknown
_HJ = _Scale(100, 1, -1)  # hJ -> J, -1 unknown
_DEGE7 = _Scale(1, 10**7)  # degE7 -> deg
_MM = _Scale(1, 1000)  # mm -> m


class _Message:
    """Shared normalisation and the default field mapping of the subset.

    Subclasses declare ``_vectors`` (float tuple fields and their exact
    lengths), ``_blobs`` (bytes fields, zero-padded to their wire length) and
    ``_texts`` (ASCII string fields and their maximum length).
    """

    mavlink_name: ClassVar[str]
    _vectors: ClassVar[Mapping[str, int]] = _spec()
    _blobs: ClassVar[Mapping[str, int]] = _spec()
    _texts: ClassVar[Mapping[str, int]] = _spec()

    def __post_init__(self) -> None:
        for name, size in self._vectors.items():
            object.__setattr__(self, name, _floats(self, name, size))
        for name, size in self._blobs.items():
            object.__setattr__(self, name, _blob(self, name, size))
        for name, size in self._texts.items():
            _text(self, name, size)

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        return {f.name: _wire_value(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units).

        Non-ASCII characters of received text (pymavlink decodes char arrays
        as ASCII with replacement) become ``?``.
        """
        values = {f.name: wire[f.name] for f in fields(cls)}
        for name in cls._texts:
            values[name] = str(values[name]).encode("ascii", "replace").decode()
        return cls(**values)


def _floats(msg: object, name: str, size: int) -> tuple[float, ...]:
    value = getattr(msg, name)
    try:
        floats = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        floats = ()
    _check(len(floats) == size, msg, name, value, f"{size} numbers")
    return floats


def _blob(msg: object, name: str, size: int) -> bytes:
    value = getattr(msg, name)
    try:
        ok = isinstance(value, bytes | bytearray | list | tuple)
        blob = bytes(value) if ok else b""
    except ValueError:
        ok, blob = False, b""
    _check(ok and len(blob) <= size, msg, name, value, f"at most {size} bytes")
    return blob.ljust(size, b"\0")


def _text(msg: object, name: str, size: int) -> None:
    value = getattr(msg, name)
    ok = isinstance(value, str) and value.isascii() and len(value) <= size
    _check(ok, msg, name, value, f"ASCII text of at most {size} characters")


def _check(ok: bool, msg: object, name: str, value: object, expected: str) -> None:
    if not ok:
        cls = type(msg).__name__
        raise ProtocolError(f"{cls}.{name} = {value!r}: expected {expected}")


def _wire_value(value: object) -> object:
    return value.encode("ascii") if isinstance(value, str) else value


def _triple(wire: Mapping[str, Any], *names: str) -> Vec3:
    a, b, c = (wire[n] for n in names)
    return (a, b, c)


@dataclass(frozen=True, kw_only=True)
class Heartbeat(_Message):
    """HEARTBEAT (#0): identity and state, sent at 1 Hz by every component.

    Attributes:
        type: MAV_TYPE (2 quadrotor, 6 GCS, 18 onboard controller).
        autopilot: MAV_AUTOPILOT (12 PX4, 3 ArduPilot, 0 generic, 8 invalid).
        base_mode: MAV_MODE_FLAG bits (1 custom mode enabled, 128 armed).
        custom_mode: Autopilot-specific mode (PX4: main << 16 | sub << 24).
        system_status: MAV_STATE (3 standby, 4 active, 5 critical).
        mavlink_version: MAVLink version field, always 3.
    """

    mavlink_name: ClassVar[str] = "HEARTBEAT"
    type: int
    autopilot: int
    base_mode: int
    custom_mode: int
    system_status: int
    mavlink_version: int = 3


@dataclass(frozen=True, kw_only=True)
class SysStatus(_Message):
    """SYS_STATUS (#1): sensor health bitmasks, load and main battery.

    Attributes:
        onboard_control_sensors_present: MAV_SYS_STATUS_SENSOR bits present.
        onboard_control_sensors_enabled: MAV_SYS_STATUS_SENSOR bits enabled.
        onboard_control_sensors_health: MAV_SYS_STATUS_SENSOR bits healthy.
        load_percent: Main loop load [%] (wire: d%).
        voltage_battery_v: Battery voltage [V], NaN if unknown (wire: mV).
        current_battery_a: Battery current [A], NaN if unknown (wire: cA).
        battery_remaining_percent: Remaining energy [%], NaN if unknown.
        drop_rate_comm_percent: Communication drop rate [%] (wire: c%).
        errors_comm: Communication error count.
        errors_count1: Autopilot-specific error count.
        errors_count2: Autopilot-specific error count.
        errors_count3: Autopilot-specific error count.
        errors_count4: Autopilot-specific error count.
        onboard_control_sensors_present_extended: Extended bits present.
        onboard_control_sensors_enabled_extended: Extended bits enabled.
        onboard_control_sensors_health_extended: Extended bits healthy.
    """

    mavlink_name: ClassVar[str] = "SYS_STATUS"
    onboard_control_sensors_present: int = 0
    onboard_control_sensors_enabled: int = 0
    onboard_control_sensors_health: int = 0
    load_percent: float = 0.0
    voltage_battery_v: float = math.nan
    current_battery_a: float = math.nan
    battery_remaining_percent: float = math.nan
    drop_rate_comm_percent: float = 0.0
    errors_comm: int = 0
    errors_count1: int = 0
    errors_count2: int = 0
    errors_count3: int = 0
    errors_count4: int = 0
    onboard_control_sensors_present_extended: int = 0
    onboard_control_sensors_enabled_extended: int = 0
    onboard_control_sensors_health_extended: int = 0

    _CONVERTED: ClassVar[Mapping[str, tuple[str, _Scale]]] = MappingProxyType(
        {
            "load_percent": ("load", _DECI_PERCENT),
            "voltage_battery_v": ("voltage_battery", _MV),
            "current_battery_a": ("current_battery", _CA),
            "battery_remaining_percent": ("battery_remaining", _PERCENT),
            "drop_rate_comm_percent": ("drop_rate_comm", _CENTI_PERCENT),
        }
    )

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        wire = super().to_wire()
        for name, (wire_name, scale) in self._CONVERTED.items():
            wire[wire_name] = scale.raw(wire.pop(name), f"SysStatus.{name}")
        return wire

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        converted = {
            name: scale.si(wire[wire_name])
            for name, (wire_name, scale) in cls._CONVERTED.items()
        }
        plain = {f.name: wire[f.name] for f in fields(cls) if f.name not in converted}
        return cls(**plain, **converted)


@dataclass(frozen=True, kw_only=True)
class SystemTime(_Message):
    """SYSTEM_TIME (#2): wall clock and boot time of the sender.

    Attributes:
        time_unix_usec: UNIX time [µs], 0 if unknown.
        time_boot_ms: Time since boot [ms].
    """

    mavlink_name: ClassVar[str] = "SYSTEM_TIME"
    time_unix_usec: int
    time_boot_ms: int


@dataclass(frozen=True, kw_only=True)
class Ping(_Message):
    """PING (#4): latency probe; the reply echoes time_usec and seq.

    Attributes:
        time_usec: Sender timestamp [µs].
        seq: Ping sequence number.
        target_system: 0 for a request, the requester's sysid in a reply.
        target_component: 0 for a request, the requester's compid in a reply.
    """

    mavlink_name: ClassVar[str] = "PING"
    time_usec: int
    seq: int
    target_system: int = 0
    target_component: int = 0


@dataclass(frozen=True, kw_only=True)
class Timesync(_Message):
    """TIMESYNC (#111): a request has tc1 = 0; the reply echoes ts1.

    This dialect (pymavlink 2.4.50) has no target_system/target_component.

    Attributes:
        tc1: Responder's time [ns]; 0 in a request.
        ts1: Requester's time [ns], echoed unchanged in the reply.
    """

    mavlink_name: ClassVar[str] = "TIMESYNC"
    tc1: int
    ts1: int


@dataclass(frozen=True, kw_only=True)
class ParamRequestRead(_Message):
    """PARAM_REQUEST_READ (#20): read one parameter by id or index.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        param_id: Parameter name (≤ 16 ASCII characters), used if index is -1.
        param_index: Parameter index, or -1 to use param_id.
    """

    mavlink_name: ClassVar[str] = "PARAM_REQUEST_READ"
    _texts = _spec(param_id=16)
    target_system: int
    target_component: int
    param_id: str = ""
    param_index: int = -1


@dataclass(frozen=True, kw_only=True)
class ParamRequestList(_Message):
    """PARAM_REQUEST_LIST (#21): ask for every parameter.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
    """

    mavlink_name: ClassVar[str] = "PARAM_REQUEST_LIST"
    target_system: int
    target_component: int


@dataclass(frozen=True, kw_only=True)
class ParamValue(_Message):
    """PARAM_VALUE (#22): one parameter, sent on request or after a set.

    Attributes:
        param_id: Parameter name (≤ 16 ASCII characters).
        param_value: Value as float32 (PX4 packs INT32 bytewise in it).
        param_type: MAV_PARAM_TYPE.
        param_count: Total number of parameters.
        param_index: Index of this parameter.
    """

    mavlink_name: ClassVar[str] = "PARAM_VALUE"
    _texts = _spec(param_id=16)
    param_id: str
    param_value: float
    param_type: int
    param_count: int
    param_index: int


@dataclass(frozen=True, kw_only=True)
class ParamSet(_Message):
    """PARAM_SET (#23): set one parameter; answered by PARAM_VALUE.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        param_id: Parameter name (≤ 16 ASCII characters).
        param_value: New value as float32.
        param_type: MAV_PARAM_TYPE.
    """

    mavlink_name: ClassVar[str] = "PARAM_SET"
    _texts = _spec(param_id=16)
    target_system: int
    target_component: int
    param_id: str
    param_value: float
    param_type: int


@dataclass(frozen=True, kw_only=True)
class Attitude(_Message):
    """ATTITUDE (#30): Euler angles of body FRD relative to NED (ZYX order).

    Attributes:
        time_boot_ms: Sender boot time [ms].
        roll: Roll angle, positive right wing down [rad].
        pitch: Pitch angle, positive nose up [rad].
        yaw: Yaw angle from north, positive clockwise from above [rad].
        rates_frd: Body angular rates about FRD x, y, z [rad/s].
    """

    mavlink_name: ClassVar[str] = "ATTITUDE"
    _vectors = _spec(rates_frd=3)
    time_boot_ms: int
    roll: float
    pitch: float
    yaw: float
    rates_frd: Vec3 = _ZERO3

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        p, q, r = self.rates_frd
        return {
            "time_boot_ms": self.time_boot_ms,
            "roll": self.roll,
            "pitch": self.pitch,
            "yaw": self.yaw,
            "rollspeed": p,
            "pitchspeed": q,
            "yawspeed": r,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_boot_ms=wire["time_boot_ms"],
            roll=wire["roll"],
            pitch=wire["pitch"],
            yaw=wire["yaw"],
            rates_frd=_triple(wire, "rollspeed", "pitchspeed", "yawspeed"),
        )


@dataclass(frozen=True, kw_only=True)
class AttitudeQuaternion(_Message):
    """ATTITUDE_QUATERNION (#31): attitude of body FRD in NED.

    MAVSDK's ``attitude_quaternion`` comes only from this message.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        q_ned_frd: Quaternion [w, x, y, z] rotating FRD vectors into NED.
        rates_frd: Body angular rates about FRD x, y, z [rad/s].
        repr_offset_q: Representation offset [w, x, y, z]; zeros if unused.
    """

    mavlink_name: ClassVar[str] = "ATTITUDE_QUATERNION"
    _vectors = _spec(q_ned_frd=4, rates_frd=3, repr_offset_q=4)
    time_boot_ms: int
    q_ned_frd: Quat
    rates_frd: Vec3 = _ZERO3
    repr_offset_q: Quat = _ZERO4

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        w, x, y, z = self.q_ned_frd
        p, q, r = self.rates_frd
        return {
            "time_boot_ms": self.time_boot_ms,
            **{"q1": w, "q2": x, "q3": y, "q4": z},
            **{"rollspeed": p, "pitchspeed": q, "yawspeed": r},
            "repr_offset_q": self.repr_offset_q,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_boot_ms=wire["time_boot_ms"],
            q_ned_frd=(wire["q1"], wire["q2"], wire["q3"], wire["q4"]),
            rates_frd=_triple(wire, "rollspeed", "pitchspeed", "yawspeed"),
            repr_offset_q=wire["repr_offset_q"],
        )


@dataclass(frozen=True, kw_only=True)
class LocalPositionNed(_Message):
    """LOCAL_POSITION_NED (#32): position and velocity from the EKF origin.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        pos_ned: Position in local NED [m].
        vel_ned: Velocity in local NED [m/s].
    """

    mavlink_name: ClassVar[str] = "LOCAL_POSITION_NED"
    _vectors = _spec(pos_ned=3, vel_ned=3)
    time_boot_ms: int
    pos_ned: Vec3
    vel_ned: Vec3

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        x, y, z = self.pos_ned
        vx, vy, vz = self.vel_ned
        return {
            "time_boot_ms": self.time_boot_ms,
            **{"x": x, "y": y, "z": z, "vx": vx, "vy": vy, "vz": vz},
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_boot_ms=wire["time_boot_ms"],
            pos_ned=_triple(wire, "x", "y", "z"),
            vel_ned=_triple(wire, "vx", "vy", "vz"),
        )


def _attitude_target_wire(q_ned_frd: Quat, rates_frd: Vec3) -> Wire:
    p, q, r = rates_frd
    return {
        "q": q_ned_frd,
        "body_roll_rate": p,
        "body_pitch_rate": q,
        "body_yaw_rate": r,
    }


def _attitude_target_rates(wire: Mapping[str, Any]) -> Vec3:
    return _triple(wire, "body_roll_rate", "body_pitch_rate", "body_yaw_rate")


@dataclass(frozen=True, kw_only=True)
class SetAttitudeTarget(_Message):
    """SET_ATTITUDE_TARGET (#82): the offboard attitude + thrust setpoint.

    ``type_mask`` bits mean *ignore*: 1, 2, 4 body roll/pitch/yaw rate,
    32 THRUST_BODY_SET (use thrust_body), 64 thrust, 128 attitude; attitude +
    thrust is 7. ``thrust_body`` is the MAVLink 2 extension missing from
    pymavlink 2.4.50's dialect; ``protocol.codec`` encodes and decodes it
    from payload bytes 39..51.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        target_system: Vehicle sysid (0 = any).
        target_component: Vehicle compid (0 = any).
        type_mask: ATTITUDE_TARGET_TYPEMASK bits (set = ignore).
        q_ned_frd: Desired attitude [w, x, y, z], FRD vectors into NED.
        thrust: Collective thrust, normalised 0..1 (-1..1 if reversible).
        rates_frd: Desired body rates about FRD x, y, z [rad/s].
        thrust_body: 3D thrust in body FRD, normalised -1..1 (PX4 only).
    """

    mavlink_name: ClassVar[str] = "SET_ATTITUDE_TARGET"
    _vectors = _spec(q_ned_frd=4, rates_frd=3, thrust_body=3)
    time_boot_ms: int
    target_system: int
    target_component: int
    type_mask: int
    q_ned_frd: Quat
    thrust: float
    rates_frd: Vec3 = _ZERO3
    thrust_body: Vec3 = _ZERO3

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        return {
            "time_boot_ms": self.time_boot_ms,
            "target_system": self.target_system,
            "target_component": self.target_component,
            "type_mask": self.type_mask,
            **_attitude_target_wire(self.q_ned_frd, self.rates_frd),
            "thrust": self.thrust,
            "thrust_body": self.thrust_body,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_boot_ms=wire["time_boot_ms"],
            target_system=wire["target_system"],
            target_component=wire["target_component"],
            type_mask=wire["type_mask"],
            q_ned_frd=wire["q"],
            thrust=wire["thrust"],
            rates_frd=_attitude_target_rates(wire),
            thrust_body=wire.get("thrust_body", _ZERO3),
        )


@dataclass(frozen=True, kw_only=True)
class AttitudeTarget(_Message):
    """ATTITUDE_TARGET (#83): the vehicle's report of the commanded attitude.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        type_mask: ATTITUDE_TARGET_TYPEMASK bits (set = ignore).
        q_ned_frd: Commanded attitude [w, x, y, z], FRD vectors into NED.
        thrust: Collective thrust, normalised 0..1.
        rates_frd: Commanded body rates about FRD x, y, z [rad/s].
    """

    mavlink_name: ClassVar[str] = "ATTITUDE_TARGET"
    _vectors = _spec(q_ned_frd=4, rates_frd=3)
    time_boot_ms: int
    type_mask: int
    q_ned_frd: Quat
    thrust: float
    rates_frd: Vec3 = _ZERO3

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        return {
            "time_boot_ms": self.time_boot_ms,
            "type_mask": self.type_mask,
            **_attitude_target_wire(self.q_ned_frd, self.rates_frd),
            "thrust": self.thrust,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_boot_ms=wire["time_boot_ms"],
            type_mask=wire["type_mask"],
            q_ned_frd=wire["q"],
            thrust=wire["thrust"],
            rates_frd=_attitude_target_rates(wire),
        )


@dataclass(frozen=True, kw_only=True)
class CommandLong(_Message):
    """COMMAND_LONG (#76): a command with seven float parameters.

    Attributes:
        target_system: Target sysid.
        target_component: Target compid.
        command: MAV_CMD (400 arm/disarm, 176 set mode, 512 request message).
        confirmation: 0 first, incremented on each retry.
        param1: Command parameter 1 (meaning per MAV_CMD).
        param2: Command parameter 2.
        param3: Command parameter 3.
        param4: Command parameter 4.
        param5: Command parameter 5.
        param6: Command parameter 6.
        param7: Command parameter 7.
    """

    mavlink_name: ClassVar[str] = "COMMAND_LONG"
    target_system: int
    target_component: int
    command: int
    confirmation: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    param5: float = 0.0
    param6: float = 0.0
    param7: float = 0.0


@dataclass(frozen=True, kw_only=True)
class CommandInt(_Message):
    """COMMAND_INT (#75): a command with a frame and integer x, y.

    Attributes:
        target_system: Target sysid.
        target_component: Target compid.
        frame: MAV_FRAME of x, y, z.
        command: MAV_CMD.
        current: Unused by the command protocol (0).
        autocontinue: Unused by the command protocol (0).
        param1: Command parameter 1.
        param2: Command parameter 2.
        param3: Command parameter 3.
        param4: Command parameter 4.
        x: Latitude [degE7] or local x [m * 1e4], per frame.
        y: Longitude [degE7] or local y [m * 1e4], per frame.
        z: Altitude or local z [m], per frame.
    """

    mavlink_name: ClassVar[str] = "COMMAND_INT"
    target_system: int
    target_component: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 0
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0


@dataclass(frozen=True, kw_only=True)
class CommandAck(_Message):
    """COMMAND_ACK (#77): the one final answer to every command.

    Attributes:
        command: The MAV_CMD acknowledged.
        result: MAV_RESULT (0 accepted, 1 temporarily rejected, 2 denied,
            3 unsupported, 4 failed, 5 in progress, ...).
        progress: Progress [%] while IN_PROGRESS, 255 if unknown.
        result_param2: Command-specific additional result.
        target_system: The requester's sysid (MAVSDK drops other non-zero ids).
        target_component: The requester's compid.
    """

    mavlink_name: ClassVar[str] = "COMMAND_ACK"
    command: int
    result: int
    progress: int = 0
    result_param2: int = 0
    target_system: int = 0
    target_component: int = 0


@dataclass(frozen=True, kw_only=True)
class MissionRequestList(_Message):
    """MISSION_REQUEST_LIST (#43): ask how many mission items there are.

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        mission_type: MAV_MISSION_TYPE (0 mission).
    """

    mavlink_name: ClassVar[str] = "MISSION_REQUEST_LIST"
    target_system: int
    target_component: int
    mission_type: int = 0


@dataclass(frozen=True, kw_only=True)
class MissionCount(_Message):
    """MISSION_COUNT (#44): number of mission items (no opaque_id here).

    Attributes:
        target_system: Requester sysid.
        target_component: Requester compid.
        count: Number of items.
        mission_type: MAV_MISSION_TYPE (0 mission).
    """

    mavlink_name: ClassVar[str] = "MISSION_COUNT"
    target_system: int
    target_component: int
    count: int
    mission_type: int = 0


@dataclass(frozen=True, kw_only=True)
class StatusText(_Message):
    """STATUSTEXT (#253): a human-readable status line.

    Attributes:
        severity: MAV_SEVERITY (0 emergency .. 7 debug; 6 info).
        text: Up to 50 ASCII characters.
        id: Id of a multi-chunk text, 0 for a single chunk.
        chunk_seq: Chunk index within a multi-chunk text.
    """

    mavlink_name: ClassVar[str] = "STATUSTEXT"
    _texts = _spec(text=50)
    severity: int
    text: str
    id: int = 0
    chunk_seq: int = 0


@dataclass(frozen=True, kw_only=True)
class AutopilotVersion(_Message):
    """AUTOPILOT_VERSION (#148): versions and MAV_PROTOCOL_CAPABILITY bits.

    Byte arrays are zero-padded to their wire length (8, 8, 8, 18).

    Attributes:
        capabilities: MAV_PROTOCOL_CAPABILITY bits.
        flight_sw_version: Firmware version (major << 24 | minor << 16 | ...).
        middleware_sw_version: Middleware version.
        os_sw_version: Operating system version.
        board_version: Hardware version.
        flight_custom_version: Custom firmware version (e.g. git hash), 8 B.
        middleware_custom_version: Custom middleware version, 8 B.
        os_custom_version: Custom OS version, 8 B.
        vendor_id: Board vendor id.
        product_id: Board product id.
        uid: Unique hardware id (0 if unknown).
        uid2: Extended unique id, 18 B.
    """

    mavlink_name: ClassVar[str] = "AUTOPILOT_VERSION"
    _blobs = _spec(
        flight_custom_version=8,
        middleware_custom_version=8,
        os_custom_version=8,
        uid2=18,
    )
    capabilities: int
    flight_sw_version: int = 0
    middleware_sw_version: int = 0
    os_sw_version: int = 0
    board_version: int = 0
    flight_custom_version: bytes = b""
    middleware_custom_version: bytes = b""
    os_custom_version: bytes = b""
    vendor_id: int = 0
    product_id: int = 0
    uid: int = 0
    uid2: bytes = b""


@dataclass(frozen=True, kw_only=True)
class HomePosition(_Message):
    """HOME_POSITION (#242): the home (takeoff) position.

    Attributes:
        latitude_deg: Latitude (WGS84) [deg] (wire: degE7).
        longitude_deg: Longitude (WGS84) [deg] (wire: degE7).
        altitude_m: Altitude above mean sea level [m] (wire: mm).
        pos_ned: Home in the local NED frame [m].
        q: Surface-normal-and-heading quaternion [w, x, y, z].
        approach_ned: Approach vector end point in local NED [m].
        time_usec: Timestamp [µs] (UNIX or since boot), 0 if unknown.
    """

    mavlink_name: ClassVar[str] = "HOME_POSITION"
    _vectors = _spec(pos_ned=3, q=4, approach_ned=3)
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    pos_ned: Vec3 = _ZERO3
    q: Quat = _IDENTITY_Q
    approach_ned: Vec3 = _ZERO3
    time_usec: int = 0

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        x, y, z = self.pos_ned
        ax, ay, az = self.approach_ned
        return {
            "latitude": _DEGE7.raw(self.latitude_deg, "HomePosition.latitude_deg"),
            "longitude": _DEGE7.raw(self.longitude_deg, "HomePosition.longitude_deg"),
            "altitude": _MM.raw(self.altitude_m, "HomePosition.altitude_m"),
            **{"x": x, "y": y, "z": z, "q": self.q},
            **{"approach_x": ax, "approach_y": ay, "approach_z": az},
            "time_usec": self.time_usec,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            latitude_deg=_DEGE7.si(wire["latitude"]),
            longitude_deg=_DEGE7.si(wire["longitude"]),
            altitude_m=_MM.si(wire["altitude"]),
            pos_ned=_triple(wire, "x", "y", "z"),
            q=wire["q"],
            approach_ned=_triple(wire, "approach_x", "approach_y", "approach_z"),
            time_usec=wire["time_usec"],
        )


@dataclass(frozen=True, kw_only=True)
class ExtendedSysState(_Message):
    """EXTENDED_SYS_STATE (#245): landed state (MAVSDK ``in_air``).

    Attributes:
        vtol_state: MAV_VTOL_STATE (0 undefined for a multicopter).
        landed_state: MAV_LANDED_STATE (1 on ground, 2 in air, 3 takeoff,
            4 landing).
    """

    mavlink_name: ClassVar[str] = "EXTENDED_SYS_STATE"
    vtol_state: int = 0
    landed_state: int


@dataclass(frozen=True, kw_only=True)
class BatteryStatus(_Message):
    """BATTERY_STATUS (#147): one battery (MAVSDK prefers it to SYS_STATUS).

    Attributes:
        id: Battery id.
        battery_function: MAV_BATTERY_FUNCTION.
        type: MAV_BATTERY_TYPE.
        temperature_degc: Temperature [°C], NaN if unknown (wire: cdegC).
        voltages_v: Cells 1..10 [V], NaN if unused (wire: mV, UINT16_MAX).
        current_battery_a: Current [A], NaN if unknown (wire: cA).
        current_consumed_c: Charge consumed [C], NaN if unknown (wire: mAh).
        energy_consumed_j: Energy consumed [J], NaN if unknown (wire: hJ).
        battery_remaining_percent: Remaining [%], NaN if unknown.
        time_remaining: Remaining time [s], 0 if unknown.
        charge_state: MAV_BATTERY_CHARGE_STATE.
        voltages_ext_v: Cells 11..14 [V], NaN if unused (wire: mV, 0).
        mode: MAV_BATTERY_MODE.
        fault_bitmask: MAV_BATTERY_FAULT bits.
    """

    mavlink_name: ClassVar[str] = "BATTERY_STATUS"
    _vectors = _spec(voltages_v=10, voltages_ext_v=4)
    id: int = 0
    battery_function: int = 0
    type: int = 0
    temperature_degc: float = math.nan
    voltages_v: tuple[float, ...] = (math.nan,) * 10
    current_battery_a: float = math.nan
    current_consumed_c: float = math.nan
    energy_consumed_j: float = math.nan
    battery_remaining_percent: float = math.nan
    time_remaining: int = 0
    charge_state: int = 0
    voltages_ext_v: tuple[float, ...] = (math.nan,) * 4
    mode: int = 0
    fault_bitmask: int = 0

    _CONVERTED: ClassVar[Mapping[str, tuple[str, _Scale]]] = MappingProxyType(
        {
            "temperature_degc": ("temperature", _CDEGC),
            "current_battery_a": ("current_battery", _CA),
            "current_consumed_c": ("current_consumed", _MAH),
            "energy_consumed_j": ("energy_consumed", _HJ),
            "battery_remaining_percent": ("battery_remaining", _PERCENT),
        }
    )

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        wire = super().to_wire()
        for name, (wire_name, scale) in self._CONVERTED.items():
            wire[wire_name] = scale.raw(wire.pop(name), f"BatteryStatus.{name}")
        cells, ext = wire.pop("voltages_v"), wire.pop("voltages_ext_v")
        wire["voltages"] = [_MV.raw(v, "BatteryStatus.voltages_v") for v in cells]
        wire["voltages_ext"] = [
            _MV_EXT.raw(v, "BatteryStatus.voltages_ext_v") for v in ext
        ]
        return wire

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        converted = {
            name: scale.si(wire[wire_name])
            for name, (wire_name, scale) in cls._CONVERTED.items()
        }
        converted["voltages_v"] = tuple(_MV.si(v) for v in wire["voltages"])
        converted["voltages_ext_v"] = tuple(_MV_EXT.si(v) for v in wire["voltages_ext"])
        plain = {f.name: wire[f.name] for f in fields(cls) if f.name not in converted}
        return cls(**plain, **converted)


@dataclass(frozen=True, kw_only=True)
class Odometry(_Message):
    """ODOMETRY (#331): pose and twist, e.g. mocap into the vehicle.

    Field names assume this project's frames, frame_id MAV_FRAME_LOCAL_NED
    (1) and child_frame_id MAV_FRAME_BODY_FRD (12); with other frame ids the
    values are carried unchanged and mean "in frame_id" / "in child frame".
    MAVLink 2 only (id > 255).

    Attributes:
        time_usec: Timestamp [µs] (UNIX or since boot).
        frame_id: MAV_FRAME of the pose (1 LOCAL_NED, 20 LOCAL_FRD).
        child_frame_id: MAV_FRAME of the twist (12 BODY_FRD).
        pos_ned: Position in frame_id [m].
        q_ned_frd: Attitude [w, x, y, z], child vectors into frame_id.
        vel_frd: Linear velocity in the child frame [m/s]; NaN if unknown.
        rates_frd: Angular rates in the child frame [rad/s]; NaN if unknown.
        pose_covariance: Upper triangle of the 6x6 pose covariance (21);
            first element NaN if unknown.
        velocity_covariance: Same for the twist (21).
        reset_counter: Incremented at each estimate reset.
        estimator_type: MAV_ESTIMATOR_TYPE (6 mocap, 4 vision, 5 VIO).
        quality: Quality [%], 0 unknown, -1 failed.
    """

    mavlink_name: ClassVar[str] = "ODOMETRY"
    _vectors = _spec(
        pos_ned=3,
        q_ned_frd=4,
        vel_frd=3,
        rates_frd=3,
        pose_covariance=21,
        velocity_covariance=21,
    )
    time_usec: int
    frame_id: int = 1
    child_frame_id: int = 12
    pos_ned: Vec3
    q_ned_frd: Quat
    vel_frd: Vec3 = (math.nan, math.nan, math.nan)
    rates_frd: Vec3 = (math.nan, math.nan, math.nan)
    pose_covariance: tuple[float, ...] = _NAN_COV21
    velocity_covariance: tuple[float, ...] = _NAN_COV21
    reset_counter: int = 0
    estimator_type: int = 0
    quality: int = 0

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        x, y, z = self.pos_ned
        vx, vy, vz = self.vel_frd
        p, q, r = self.rates_frd
        return {
            "time_usec": self.time_usec,
            "frame_id": self.frame_id,
            "child_frame_id": self.child_frame_id,
            **{"x": x, "y": y, "z": z, "q": self.q_ned_frd},
            **{"vx": vx, "vy": vy, "vz": vz},
            **{"rollspeed": p, "pitchspeed": q, "yawspeed": r},
            "pose_covariance": self.pose_covariance,
            "velocity_covariance": self.velocity_covariance,
            "reset_counter": self.reset_counter,
            "estimator_type": self.estimator_type,
            "quality": self.quality,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_usec=wire["time_usec"],
            frame_id=wire["frame_id"],
            child_frame_id=wire["child_frame_id"],
            pos_ned=_triple(wire, "x", "y", "z"),
            q_ned_frd=wire["q"],
            vel_frd=_triple(wire, "vx", "vy", "vz"),
            rates_frd=_triple(wire, "rollspeed", "pitchspeed", "yawspeed"),
            pose_covariance=wire["pose_covariance"],
            velocity_covariance=wire["velocity_covariance"],
            reset_counter=wire["reset_counter"],
            estimator_type=wire["estimator_type"],
            quality=wire["quality"],
        )


@dataclass(frozen=True, kw_only=True)
class AttPosMocap(_Message):
    """ATT_POS_MOCAP (#138): motion-capture attitude and position.

    Attributes:
        time_usec: Timestamp [µs] (UNIX or since boot).
        q_ned_frd: Attitude [w, x, y, z], FRD vectors into NED.
        pos_ned: Position in local NED [m].
        covariance: Upper triangle of the 6x6 pose covariance (21); first
            element NaN if unknown.
    """

    mavlink_name: ClassVar[str] = "ATT_POS_MOCAP"
    _vectors = _spec(q_ned_frd=4, pos_ned=3, covariance=21)
    time_usec: int
    q_ned_frd: Quat
    pos_ned: Vec3
    covariance: tuple[float, ...] = _NAN_COV21

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        x, y, z = self.pos_ned
        return {
            "time_usec": self.time_usec,
            "q": self.q_ned_frd,
            **{"x": x, "y": y, "z": z},
            "covariance": self.covariance,
        }

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        return cls(
            time_usec=wire["time_usec"],
            q_ned_frd=wire["q"],
            pos_ned=_triple(wire, "x", "y", "z"),
            covariance=wire["covariance"],
        )


@dataclass(frozen=True, kw_only=True)
class FileTransferProtocol(_Message):
    """FILE_TRANSFER_PROTOCOL (#110): one MAVFTP packet.

    Attributes:
        target_network: Network id (0 for the local network).
        target_system: Target sysid.
        target_component: Target compid.
        payload: MAVFTP packet, zero-padded to 251 bytes (opcode 129 = NAK).
    """

    mavlink_name: ClassVar[str] = "FILE_TRANSFER_PROTOCOL"
    _blobs = _spec(payload=251)
    target_network: int = 0
    target_system: int
    target_component: int
    payload: bytes


@dataclass(frozen=True, kw_only=True)
class RequestDataStream(_Message):
    """REQUEST_DATA_STREAM (#66): legacy stream-rate request (MAVProxy).

    Attributes:
        target_system: Vehicle sysid.
        target_component: Vehicle compid.
        req_stream_id: MAV_DATA_STREAM (0 all).
        req_message_rate: Requested rate [Hz].
        start_stop: 1 start, 0 stop.
    """

    mavlink_name: ClassVar[str] = "REQUEST_DATA_STREAM"
    target_system: int
    target_component: int
    req_stream_id: int
    req_message_rate: int
    start_stop: int


@dataclass(frozen=True, kw_only=True)
class FollowTarget(_Message):
    """FOLLOW_TARGET (#144): a target's global position and motion.

    common.xml leaves the frame of vel/acc/rates implicit, so their MAVLink
    names are kept.

    Attributes:
        timestamp: Timestamp [ms] (UNIX or since boot).
        est_capabilities: Bits: 0 position, 1 velocity, 2 acceleration,
            3 attitude + rates.
        lat_deg: Latitude (WGS84) [deg] (wire: degE7).
        lon_deg: Longitude (WGS84) [deg] (wire: degE7).
        alt: Altitude above mean sea level [m].
        vel: Target velocity [m/s], zeros if unknown.
        acc: Target acceleration [m/s²], zeros if unknown.
        attitude_q: Target attitude [w, x, y, z], (1, 0, 0, 0) if unknown.
        rates: Target angular rates [rad/s], zeros if unknown.
        position_cov: Position uncertainty (eph, epv, ...) [m].
        custom_state: Button states or switches of a tracker device.
    """

    mavlink_name: ClassVar[str] = "FOLLOW_TARGET"
    _vectors = _spec(vel=3, acc=3, attitude_q=4, rates=3, position_cov=3)
    timestamp: int
    est_capabilities: int
    lat_deg: float
    lon_deg: float
    alt: float
    vel: Vec3 = _ZERO3
    acc: Vec3 = _ZERO3
    attitude_q: Quat = _IDENTITY_Q
    rates: Vec3 = _ZERO3
    position_cov: Vec3 = _ZERO3
    custom_state: int = 0

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        wire = super().to_wire()
        wire["lat"] = _DEGE7.raw(wire.pop("lat_deg"), "FollowTarget.lat_deg")
        wire["lon"] = _DEGE7.raw(wire.pop("lon_deg"), "FollowTarget.lon_deg")
        return wire

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units)."""
        converted = {
            "lat_deg": _DEGE7.si(wire["lat"]),
            "lon_deg": _DEGE7.si(wire["lon"]),
        }
        plain = {f.name: wire[f.name] for f in fields(cls) if f.name not in converted}
        return cls(**plain, **converted)


@dataclass(frozen=True)
class Unknown:
    """A valid frame of a message outside this subset (never encoded).

    Attributes:
        msg_id: MAVLink message id.
        name: MAVLink message name from the dialect, e.g. ``"GPS_RAW_INT"``.
    """

    msg_id: int
    name: str


Message = (
    Heartbeat
    | SysStatus
    | SystemTime
    | Ping
    | Timesync
    | ParamRequestRead
    | ParamRequestList
    | ParamValue
    | ParamSet
    | Attitude
    | AttitudeQuaternion
    | LocalPositionNed
    | SetAttitudeTarget
    | AttitudeTarget
    | CommandLong
    | CommandInt
    | CommandAck
    | MissionRequestList
    | MissionCount
    | StatusText
    | AutopilotVersion
    | HomePosition
    | ExtendedSysState
    | BatteryStatus
    | Odometry
    | AttPosMocap
    | FileTransferProtocol
    | RequestDataStream
    | FollowTarget
)
"""Any message of the subset (what ``Codec.encode`` accepts)."""

MESSAGE_TYPES: Mapping[str, type[Message]] = MappingProxyType(
    {cls.mavlink_name: cls for cls in Message.__args__}
)
"""MAVLink message name -> dataclass, for every message of the subset."""
