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
a decoded pymavlink message's fields. Both follow each class's declarative
``wire_fields`` table (`protocol.messages.base`). ``protocol.codec`` does the
bytes.

Modules: ``base`` (the shared machinery), ``system`` (heartbeat, status,
time, versions, battery), ``params``, ``commands`` (commands, missions,
streams, MAVFTP), ``state`` (attitude, position, home, a followed target),
``setpoints`` (attitude setpoints) and ``mocap`` (external pose estimates).
"""

from collections.abc import Mapping
from types import MappingProxyType

from protocol.messages.base import Quat, Unknown, Vec3, Wire
from protocol.messages.commands import (
    CommandAck,
    CommandInt,
    CommandLong,
    FileTransferProtocol,
    MissionCount,
    MissionRequestList,
    RequestDataStream,
)
from protocol.messages.mocap import AttPosMocap, Odometry
from protocol.messages.params import (
    ParamRequestList,
    ParamRequestRead,
    ParamSet,
    ParamValue,
)
from protocol.messages.setpoints import AttitudeTarget, SetAttitudeTarget
from protocol.messages.state import (
    Attitude,
    AttitudeQuaternion,
    FollowTarget,
    HomePosition,
    LocalPositionNed,
)
from protocol.messages.system import (
    AutopilotVersion,
    BatteryStatus,
    ExtendedSysState,
    Heartbeat,
    Ping,
    StatusText,
    SysStatus,
    SystemTime,
    Timesync,
)

__all__ = [
    "MESSAGE_TYPES",
    "AttPosMocap",
    "Attitude",
    "AttitudeQuaternion",
    "AttitudeTarget",
    "AutopilotVersion",
    "BatteryStatus",
    "CommandAck",
    "CommandInt",
    "CommandLong",
    "ExtendedSysState",
    "FileTransferProtocol",
    "FollowTarget",
    "Heartbeat",
    "HomePosition",
    "LocalPositionNed",
    "Message",
    "MissionCount",
    "MissionRequestList",
    "Odometry",
    "ParamRequestList",
    "ParamRequestRead",
    "ParamSet",
    "ParamValue",
    "Ping",
    "Quat",
    "RequestDataStream",
    "SetAttitudeTarget",
    "StatusText",
    "SysStatus",
    "SystemTime",
    "Timesync",
    "Unknown",
    "Vec3",
    "Wire",
]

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
