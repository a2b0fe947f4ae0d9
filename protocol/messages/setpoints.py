"""The attitude setpoint into the vehicle and the vehicle's report of it."""

from dataclasses import dataclass
from typing import ClassVar

from protocol.messages.base import (
    ZERO3,
    BaseMessage,
    Floats,
    Quat,
    Split,
    Vec3,
    wire_map,
)

BODY_RATES = Split("body_roll_rate", "body_pitch_rate", "body_yaw_rate")
"""Body rates about FRD x, y, z as the ATTITUDE_TARGET pair carries them."""


@dataclass(frozen=True, kw_only=True)
class SetAttitudeTarget(BaseMessage):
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
        q_ned_frd: Desired attitude [w, x, y, z], FRD vectors into NED
            (wire: q).
        thrust: Collective thrust, normalised 0..1 (-1..1 if reversible).
        rates_frd: Desired body rates about FRD x, y, z [rad/s].
        thrust_body: 3D thrust in body FRD, normalised -1..1 (PX4 only);
            zeros if the decoded fields lack it.
    """

    mavlink_name: ClassVar[str] = "SET_ATTITUDE_TARGET"
    wire_fields = wire_map(
        q_ned_frd=Floats(4, wire="q"),
        rates_frd=BODY_RATES,
        thrust_body=Floats(3, optional=True),
    )
    time_boot_ms: int
    target_system: int
    target_component: int
    type_mask: int
    q_ned_frd: Quat
    thrust: float
    rates_frd: Vec3 = ZERO3
    thrust_body: Vec3 = ZERO3


@dataclass(frozen=True, kw_only=True)
class AttitudeTarget(BaseMessage):
    """ATTITUDE_TARGET (#83): the vehicle's report of the commanded attitude.

    Attributes:
        time_boot_ms: Sender boot time [ms].
        type_mask: ATTITUDE_TARGET_TYPEMASK bits (set = ignore).
        q_ned_frd: Commanded attitude [w, x, y, z], FRD vectors into NED
            (wire: q).
        thrust: Collective thrust, normalised 0..1.
        rates_frd: Commanded body rates about FRD x, y, z [rad/s].
    """

    mavlink_name: ClassVar[str] = "ATTITUDE_TARGET"
    wire_fields = wire_map(q_ned_frd=Floats(4, wire="q"), rates_frd=BODY_RATES)
    time_boot_ms: int
    type_mask: int
    q_ned_frd: Quat
    thrust: float
    rates_frd: Vec3 = ZERO3
