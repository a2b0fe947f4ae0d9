"""External pose estimates into the vehicle: ODOMETRY and ATT_POS_MOCAP."""

from dataclasses import dataclass
from typing import ClassVar

from protocol.enums import MavFrame
from protocol.messages.base import (
    NAN3,
    NAN_COV21,
    BaseMessage,
    Floats,
    Quat,
    Split,
    Vec3,
    wire_map,
)

POSITION = Split("x", "y", "z")
"""A position in the pose frame as both messages carry it."""


@dataclass(frozen=True, kw_only=True)
class Odometry(BaseMessage):
    """ODOMETRY (#331): pose and twist, e.g. mocap into the vehicle.

    Field names assume this project's frames, frame_id MAV_FRAME_LOCAL_NED
    (1) and child_frame_id MAV_FRAME_BODY_FRD (12); with other frame ids the
    values are carried unchanged and mean "in frame_id" / "in child frame".
    MAVLink 2 only (id > 255).

    Attributes:
        time_usec: Timestamp [µs] (UNIX or since boot).
        frame_id: MAV_FRAME of the pose (1 LOCAL_NED, 20 LOCAL_FRD).
        child_frame_id: MAV_FRAME of the twist (12 BODY_FRD).
        pos_ned: Position in frame_id [m] (wire: x, y, z).
        q_ned_frd: Attitude [w, x, y, z], child vectors into frame_id
            (wire: q).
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
    wire_fields = wire_map(
        pos_ned=POSITION,
        q_ned_frd=Floats(4, wire="q"),
        vel_frd=Split("vx", "vy", "vz"),
        rates_frd=Split("rollspeed", "pitchspeed", "yawspeed"),
        pose_covariance=Floats(21),
        velocity_covariance=Floats(21),
    )
    time_usec: int
    frame_id: int = int(MavFrame.LOCAL_NED)
    child_frame_id: int = int(MavFrame.BODY_FRD)
    pos_ned: Vec3
    q_ned_frd: Quat
    vel_frd: Vec3 = NAN3
    rates_frd: Vec3 = NAN3
    pose_covariance: tuple[float, ...] = NAN_COV21
    velocity_covariance: tuple[float, ...] = NAN_COV21
    reset_counter: int = 0
    estimator_type: int = 0
    quality: int = 0


@dataclass(frozen=True, kw_only=True)
class AttPosMocap(BaseMessage):
    """ATT_POS_MOCAP (#138): motion-capture attitude and position.

    Attributes:
        time_usec: Timestamp [µs] (UNIX or since boot).
        q_ned_frd: Attitude [w, x, y, z], FRD vectors into NED (wire: q).
        pos_ned: Position in local NED [m] (wire: x, y, z).
        covariance: Upper triangle of the 6x6 pose covariance (21); first
            element NaN if unknown.
    """

    mavlink_name: ClassVar[str] = "ATT_POS_MOCAP"
    wire_fields = wire_map(
        q_ned_frd=Floats(4, wire="q"), pos_ned=POSITION, covariance=Floats(21)
    )
    time_usec: int
    q_ned_frd: Quat
    pos_ned: Vec3
    covariance: tuple[float, ...] = NAN_COV21
