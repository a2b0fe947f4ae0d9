"""Who is there and how it is: heartbeat, status, time, versions, battery."""

import math
from dataclasses import dataclass
from typing import ClassVar

from protocol.messages.base import (
    CA,
    CDEGC,
    CENTI_PERCENT,
    DECI_PERCENT,
    HJ,
    MAH,
    MV,
    MV_EXT,
    PERCENT,
    BaseMessage,
    Blob,
    Floats,
    Scaled,
    Text,
    wire_map,
)


@dataclass(frozen=True, kw_only=True)
class Heartbeat(BaseMessage):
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
class SysStatus(BaseMessage):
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
    wire_fields = wire_map(
        load_percent=Scaled("load", DECI_PERCENT),
        voltage_battery_v=Scaled("voltage_battery", MV),
        current_battery_a=Scaled("current_battery", CA),
        battery_remaining_percent=Scaled("battery_remaining", PERCENT),
        drop_rate_comm_percent=Scaled("drop_rate_comm", CENTI_PERCENT),
    )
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


@dataclass(frozen=True, kw_only=True)
class SystemTime(BaseMessage):
    """SYSTEM_TIME (#2): wall clock and boot time of the sender.

    Attributes:
        time_unix_usec: UNIX time [µs], 0 if unknown.
        time_boot_ms: Time since boot [ms].
    """

    mavlink_name: ClassVar[str] = "SYSTEM_TIME"
    time_unix_usec: int
    time_boot_ms: int


@dataclass(frozen=True, kw_only=True)
class Ping(BaseMessage):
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
class Timesync(BaseMessage):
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
class StatusText(BaseMessage):
    """STATUSTEXT (#253): a human-readable status line.

    Attributes:
        severity: MAV_SEVERITY (0 emergency .. 7 debug; 6 info).
        text: Up to 50 ASCII characters.
        id: Id of a multi-chunk text, 0 for a single chunk.
        chunk_seq: Chunk index within a multi-chunk text.
    """

    mavlink_name: ClassVar[str] = "STATUSTEXT"
    wire_fields = wire_map(text=Text(50))
    severity: int
    text: str
    id: int = 0
    chunk_seq: int = 0


@dataclass(frozen=True, kw_only=True)
class AutopilotVersion(BaseMessage):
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
    wire_fields = wire_map(
        flight_custom_version=Blob(8),
        middleware_custom_version=Blob(8),
        os_custom_version=Blob(8),
        uid2=Blob(18),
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
class ExtendedSysState(BaseMessage):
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
class BatteryStatus(BaseMessage):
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
    wire_fields = wire_map(
        temperature_degc=Scaled("temperature", CDEGC),
        current_battery_a=Scaled("current_battery", CA),
        current_consumed_c=Scaled("current_consumed", MAH),
        energy_consumed_j=Scaled("energy_consumed", HJ),
        battery_remaining_percent=Scaled("battery_remaining", PERCENT),
        voltages_v=Floats(10, wire="voltages", scale=MV),
        voltages_ext_v=Floats(4, wire="voltages_ext", scale=MV_EXT),
    )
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
