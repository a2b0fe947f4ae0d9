"""Telemetry messages from the vehicle's state, and when to send them.

Inside sitl everything is world (z up) and body FLU; MAVLink is NED and
FRD. The conversion happens here, once, through ``protocol.frames``. Every
timestamp is vehicle time (``time_boot_ms``, ``time_usec`` since boot), so
a guidance process following the vehicle in accelerated mode sees a
consistent clock.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from protocol.enums import (
    EstimatorType,
    MavAutopilot,
    MavFrame,
    MavSysStatusSensor,
    MavType,
)
from protocol.frames import frd_from_flu, ned_from_world, q_ned_frd_from_q_world_flu
from protocol.messages import (
    Attitude,
    AttitudeQuaternion,
    AttitudeTarget,
    BatteryStatus,
    ExtendedSysState,
    Heartbeat,
    HomePosition,
    LocalPositionNed,
    Odometry,
    SysStatus,
)
from protocol.modes import LandedState, MavState, base_mode_for, px4_custom_mode
from protocol.modes import Px4AutoSubMode as Sub
from protocol.modes import Px4MainMode as Main
from protocol.quaternion import euler_zyx_from_q
from sitl.physics.estimate import EstimateSample
from sitl.px4.state_machine import Mode

SENSORS = int(
    MavSysStatusSensor.GYRO_3D
    | MavSysStatusSensor.ACCEL_3D
    | MavSysStatusSensor.ANGULAR_RATE_CONTROL
    | MavSysStatusSensor.ATTITUDE_STABILIZATION
    | MavSysStatusSensor.MOTOR_OUTPUTS
    | MavSysStatusSensor.BATTERY
)
"""Gyro, accel, rate control, attitude stabilisation, motor outputs, battery."""
PREARM_CHECK = int(MavSysStatusSensor.PREARM_CHECK)
GEOFENCE = int(MavSysStatusSensor.GEOFENCE)
BATTERY_CELL_V = 3.9
"""Without the ``battery`` realism effect: a 1S cell at a constant 3.9 V."""

DEFAULT_INTERVALS_S: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "ATTITUDE_QUATERNION": 0.02,
    "ATTITUDE": 0.1,
    "LOCAL_POSITION_NED": 0.02,
    "ATTITUDE_TARGET": 0.1,
    "EXTENDED_SYS_STATE": 1.0,
    "SYS_STATUS": 1.0,
    "BATTERY_STATUS": 1.0,
    "HOME_POSITION": 2.0,
}
"""Stream periods, vehicle s (SET_MESSAGE_INTERVAL changes them)."""

_MODES = {
    Mode.OFFBOARD: (Main.OFFBOARD, 0),
    Mode.HOLD: (Main.AUTO, Sub.LOITER),
    Mode.LAND: (Main.AUTO, Sub.LAND),
}


def mode_from_px4(main: int, sub: int) -> Mode | None:
    """The emulator mode for a PX4 (main, sub) mode, or None if not implemented."""
    for mode, (m, s) in _MODES.items():
        if (m, s) == (main, sub):
            return mode
    return None


@dataclass(frozen=True)
class Snapshot:
    """What telemetry reads of the vehicle at one instant (world / FLU, SI)."""

    t: float
    position_world: Sequence[float]
    velocity_world: Sequence[float]
    q_world_flu: Sequence[float]
    omega_flu: Sequence[float]
    landed: bool
    armed: bool
    mode: Mode
    failsafe: bool
    battery_v: float = BATTERY_CELL_V
    """Cell voltage, V (`sitl.physics.battery`, else the constant)."""
    battery_current_a: float = math.nan
    """Current drawn, A (NaN: not modelled)."""
    battery_remaining: float = 1.0
    """State of charge, 0 ... 1."""
    battery_consumed_c: float = math.nan
    """Charge drawn since boot, C (NaN: not modelled)."""


def ms(t: float) -> int:
    """Vehicle time in ms since boot."""
    return int(t * 1000.0)


def heartbeat(s: Snapshot) -> Heartbeat:
    """A PX4 quadrotor's heartbeat."""
    main, sub = _MODES[s.mode]
    state = MavState.CRITICAL if s.failsafe else (
        MavState.ACTIVE if s.armed else MavState.STANDBY
    )  # fmt: skip
    return Heartbeat(
        type=MavType.QUADROTOR,
        autopilot=MavAutopilot.PX4,
        base_mode=base_mode_for(main, s.armed),
        custom_mode=px4_custom_mode(main, sub),
        system_status=int(state),
    )


def attitude_quaternion(s: Snapshot) -> AttitudeQuaternion:
    """Attitude (FRD body -> NED) and body rates (FRD)."""
    q = q_ned_frd_from_q_world_flu(s.q_world_flu)
    rates = frd_from_flu(s.omega_flu)
    return AttitudeQuaternion(
        time_boot_ms=ms(s.t), q_ned_frd=tuple(map(float, q)),
        rates_frd=tuple(map(float, rates)),
    )  # fmt: skip


def attitude(s: Snapshot) -> Attitude:
    """Euler angles (NED/FRD ZYX) and body rates."""
    roll, pitch, yaw = euler_zyx_from_q(q_ned_frd_from_q_world_flu(s.q_world_flu))
    return Attitude(
        time_boot_ms=ms(s.t), roll=roll, pitch=pitch, yaw=yaw,
        rates_frd=tuple(map(float, frd_from_flu(s.omega_flu))),
    )  # fmt: skip


def local_position(s: Snapshot) -> LocalPositionNed:
    """Position and velocity in NED about the world origin."""
    return LocalPositionNed(
        time_boot_ms=ms(s.t),
        pos_ned=tuple(map(float, ned_from_world(s.position_world))),
        vel_ned=tuple(map(float, ned_from_world(s.velocity_world))),
    )


def estimated_position(sample: EstimateSample) -> LocalPositionNed:
    """The vehicle's own estimate (`sitl.physics.estimate`), stamped by its time."""
    return LocalPositionNed(
        time_boot_ms=ms(sample.t_sample),
        pos_ned=tuple(map(float, ned_from_world(sample.position_world))),
        vel_ned=tuple(map(float, ned_from_world(sample.velocity_world))),
    )


def mocap_odometry(t_sample: float, position_world: Sequence[float]) -> Odometry:
    """A position-only motion-capture sample: attitude and velocity unknown (NaN)."""
    return Odometry(
        time_usec=int(t_sample * 1e6),
        frame_id=MavFrame.LOCAL_NED,
        child_frame_id=MavFrame.BODY_FRD,
        pos_ned=tuple(map(float, ned_from_world(position_world))),
        q_ned_frd=(math.nan, math.nan, math.nan, math.nan),
        estimator_type=EstimatorType.MOCAP,
    )


def extended_sys_state(s: Snapshot) -> ExtendedSysState:
    """Landed state: on the ground or in the air."""
    landed = LandedState.ON_GROUND if s.landed else LandedState.IN_AIR
    return ExtendedSysState(landed_state=int(landed))


def sys_status(s: Snapshot, armable: bool) -> SysStatus:
    """Sensor health; the pre-arm bit says whether arming would be accepted."""
    health = SENSORS | GEOFENCE | (PREARM_CHECK if armable else 0)
    return SysStatus(
        onboard_control_sensors_present=SENSORS | PREARM_CHECK | GEOFENCE,
        onboard_control_sensors_enabled=SENSORS | PREARM_CHECK | GEOFENCE,
        onboard_control_sensors_health=health,
        voltage_battery_v=s.battery_v,
        current_battery_a=s.battery_current_a,
        battery_remaining_percent=100.0 * s.battery_remaining,
    )


def battery_status(s: Snapshot) -> BatteryStatus:
    """One 1S cell: the modelled one (realism ``battery``) or a constant 3.9 V."""
    return BatteryStatus(
        voltages_v=(s.battery_v,) + (math.nan,) * 9,
        current_battery_a=s.battery_current_a,
        current_consumed_c=s.battery_consumed_c,
        battery_remaining_percent=100.0 * s.battery_remaining,
    )


def attitude_target(
    t: float, q_ned_frd: Sequence[float], thrust: float, type_mask: int
) -> AttitudeTarget:
    """The attitude target in use, as the vehicle reports it."""
    return AttitudeTarget(
        time_boot_ms=ms(t), type_mask=type_mask,
        q_ned_frd=tuple(map(float, q_ned_frd)), thrust=float(thrust),
    )  # fmt: skip


def home_position(home_world: Sequence[float]) -> HomePosition:
    """Home: where the vehicle booted (local NED; no geodetic fix indoors)."""
    return HomePosition(
        latitude_deg=0.0,
        longitude_deg=0.0,
        altitude_m=0.0,
        pos_ned=tuple(map(float, ned_from_world(home_world))),
    )
