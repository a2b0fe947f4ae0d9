"""Where things are: the vehicle's attitude and position, its home, a target."""

from dataclasses import dataclass
from typing import ClassVar

from protocol.messages.base import (
    DEGE7,
    IDENTITY_Q,
    MM,
    ZERO3,
    ZERO4,
    BaseMessage,
    Floats,
    Quat,
    Scaled,
    Split,
    Vec3,
    wire_map,
)

RATES = Split("rollspeed", "pitchspeed", "yawspeed")
"""Body rates about FRD x, y, z as ATTITUDE and ATTITUDE_QUATERNION carry them."""


@dataclass(frozen=True, kw_only=True)
class Attitude(BaseMessage):
    """ATTITUDE (#30): Euler angles of body FRD relative to NED (ZYX order).

    Attributes:
        time_boot_ms: Sender boot time [ms].
        roll: Roll angle, positive right wing down [rad].
        pitch: Pitch angle, positive nose up [rad].
        yaw: Yaw angle from north, positive clockwise from above [rad].
        rates_frd: Body angular rates about FRD x, y, z [rad/s].
    """

    mavlink_name: ClassVar[str] = "ATTITUDE"
    wire_fields = wire_map(rates_frd=RATES)
    time_boot_ms: int
    roll: float
    pitch: float
    yaw: float
    rates_frd: Vec3 = ZERO3


@dataclass(frozen=True, kw_only=True)
class AttitudeQuaternion(BaseMessage):
    """ATTITUDE_QUATERNION (#31): attitude of body FRD in NED.

    MAVSDK's ``attitude_quaternion`` comes only from this message.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        q_ned_frd: Quaternion [w, x, y, z] rotating FRD vectors into NED
            (wire: q1..q4).
        rates_frd: Body angular rates about FRD x, y, z [rad/s].
        repr_offset_q: Representation offset [w, x, y, z]; zeros if unused.
    """

    mavlink_name: ClassVar[str] = "ATTITUDE_QUATERNION"
    wire_fields = wire_map(
        q_ned_frd=Split("q1", "q2", "q3", "q4"),
        rates_frd=RATES,
        repr_offset_q=Floats(4),
    )
    time_boot_ms: int
    q_ned_frd: Quat
    rates_frd: Vec3 = ZERO3
    repr_offset_q: Quat = ZERO4


@dataclass(frozen=True, kw_only=True)
class LocalPositionNed(BaseMessage):
    """LOCAL_POSITION_NED (#32): position and velocity from the EKF origin.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        pos_ned: Position in local NED [m].
        vel_ned: Velocity in local NED [m/s].
    """

    mavlink_name: ClassVar[str] = "LOCAL_POSITION_NED"
    wire_fields = wire_map(
        pos_ned=Split("x", "y", "z"), vel_ned=Split("vx", "vy", "vz")
    )
    time_boot_ms: int
    pos_ned: Vec3
    vel_ned: Vec3


@dataclass(frozen=True, kw_only=True)
class HomePosition(BaseMessage):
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
    wire_fields = wire_map(
        latitude_deg=Scaled("latitude", DEGE7),
        longitude_deg=Scaled("longitude", DEGE7),
        altitude_m=Scaled("altitude", MM),
        pos_ned=Split("x", "y", "z"),
        q=Floats(4),
        approach_ned=Split("approach_x", "approach_y", "approach_z"),
    )
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    pos_ned: Vec3 = ZERO3
    q: Quat = IDENTITY_Q
    approach_ned: Vec3 = ZERO3
    time_usec: int = 0


@dataclass(frozen=True, kw_only=True)
class FollowTarget(BaseMessage):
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
    wire_fields = wire_map(
        lat_deg=Scaled("lat", DEGE7),
        lon_deg=Scaled("lon", DEGE7),
        vel=Floats(3),
        acc=Floats(3),
        attitude_q=Floats(4),
        rates=Floats(3),
        position_cov=Floats(3),
    )
    timestamp: int
    est_capabilities: int
    lat_deg: float
    lon_deg: float
    alt: float
    vel: Vec3 = ZERO3
    acc: Vec3 = ZERO3
    attitude_q: Quat = IDENTITY_Q
    rates: Vec3 = ZERO3
    position_cov: Vec3 = ZERO3
    custom_state: int = 0
