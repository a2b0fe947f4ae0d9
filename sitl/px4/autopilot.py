"""The emulator's own position controller for HOLD and LAND (the failsafe).

A Crazyflie flown offboard has no position hold of its own, so the
emulator adds one, as a companion computer would, to give the offboard-
loss failsafe a controlled descent instead of a fall. It produces the same
legacy setpoints a client sends, from the true state (the emulator's
"onboard estimate"):

    a_des = KP (p_ref - p) + KD (v_ref - v)        (world, z up, m/s^2)
    F = m (a_des - g)                                (thrust vector, N)

tilted at most ``TILT_MAX`` and turned into roll, legacy pitch, a yaw rate
holding the heading, and a thrust command through the vehicle's own
command -> thrust path (`sitl.px4.thrust_command`: the profile's map on the
ideal vehicle; with realism, the battery-compensated line or the map at the
cell's voltage), so the hover it holds is level. HOLD keeps the position
where it started; LAND keeps x, y and descends at ``DESCENT_RATE`` until
the ground.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from protocol.frames import GRAVITY_M_S2, wrap_pi
from sitl.firmware.commander import LegacySetpoint
from sitl.physics.realism import Realism
from sitl.profile import Profile
from sitl.px4.thrust_command import VehicleThrust

KP = 4.0
"""Position gain, 1/s^2."""
KD = 3.0
"""Velocity gain, 1/s."""
DESCENT_RATE = 0.4
"""LAND's descent speed, m/s."""
TILT_MAX = math.radians(20.0)
"""Largest tilt the failsafe asks for, rad (the firmware's own limit)."""
YAW_GAIN = 2.0
"""Yaw rate per radian of heading error, 1/s."""


def _thrust_vector(
    profile: Profile, accel_world: Sequence[float]
) -> tuple[float, float, float]:
    """The thrust vector m (a - g), its horizontal part limited to the tilt cone."""
    m = profile.airframe.mass_kg
    g = GRAVITY_M_S2
    fx, fy, fz = m * accel_world[0], m * accel_world[1], m * (accel_world[2] + g)
    fz = max(fz, 0.2 * m * g)
    horizontal = math.hypot(fx, fy)
    limit = fz * math.tan(TILT_MAX)
    if horizontal > limit:
        fx, fy = fx * limit / horizontal, fy * limit / horizontal
    return fx, fy, fz


def setpoint_toward(
    profile: Profile,
    position: Sequence[float],
    velocity: Sequence[float],
    yaw: float,
    target_position: Sequence[float],
    target_velocity: Sequence[float],
    target_yaw: float,
    command_for: Callable[[float], float] | None = None,
) -> LegacySetpoint:
    """The legacy setpoint that flies toward the target state (world, z up).

    ``command_for``: one motor's thrust (N) -> its command (counts), the
    vehicle's (`sitl.px4.thrust_command.VehicleThrust.command_for`); None:
    the profile's ideal map.
    """
    accel = [
        KP * (target_position[i] - position[i])
        + KD * (target_velocity[i] - velocity[i])
        for i in range(3)
    ]
    fx, fy, fz = _thrust_vector(profile, accel)
    c, s = math.cos(yaw), math.sin(yaw)
    forward, left = c * fx + s * fy, -s * fx + c * fy  # in the heading frame
    pitch_nose_down = math.atan2(forward, fz)
    roll = math.atan2(-left, math.hypot(forward, fz))  # right side down +
    total = math.sqrt(fx * fx + fy * fy + fz * fz)
    if command_for is None:
        command_for = VehicleThrust(profile, Realism()).command_for
    heading_error = wrap_pi(target_yaw - yaw)
    return LegacySetpoint(
        roll_deg=math.degrees(roll),
        pitch_deg=-math.degrees(pitch_nose_down),  # legacy pitch: nose up +
        yaw_rate_deg_s=-math.degrees(YAW_GAIN * heading_error),  # clockwise +
        thrust=int(min(60000, round(command_for(total / 4.0)))),
    )


def land_target(
    hold_xy: Sequence[float], position: Sequence[float]
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """LAND's reference: hold x, y; descend at DESCENT_RATE from where it is."""
    return (hold_xy[0], hold_xy[1], position[2]), (0.0, 0.0, -DESCENT_RATE)
