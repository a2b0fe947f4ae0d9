"""A guidance `Setpoint` as the four arguments of cflib's ``send_setpoint``.

Over CRTP the Crazyflie takes the legacy RPYT setpoint (``shared/notes/
crtp.md`` §6, ``crazyflie.md`` §7): ``cf.commander.send_setpoint(roll,
pitch, yawrate, thrust)``, roll and pitch in deg (angle mode), the yaw as a
*rate* in deg/s, thrust in counts. Signs for the cflib user: + roll = right
side down, + pitch = nose **down** (cflib negates it onto the wire, where
the firmware's legacy pitch is + nose up), + yaw rate = clockwise seen from
above (the firmware takes minus the field as its counter-clockwise rate).

The guidance setpoint holds ``q_ned_frd`` (body FRD into NED) and
normalized thrust. `cflib_setpoint` turns it into:

- **roll, pitch at the vehicle's current yaw**: the body z axis of ``q``
  (the thrust direction, ``z = R(q) e3`` in NED) expressed in the heading
  frame of the vehicle's yaw ``psi`` (``h = Rz(-psi) z``), then
  ``roll = asin(-h_y)``, ``pitch_ned = atan2(h_x, h_z)`` (ZYX Euler angles,
  NED/FRD) and cflib's pitch ``= -pitch_ned``. The Crazyflie applies roll
  and pitch in its own heading, so a yaw still turning cannot tilt the
  thrust the wrong way; at ``psi`` equal to the yaw of ``q`` these are
  exactly the Euler angles of ``q``.
- **the yaw rate that holds the yaw of the yaw mode**: with the yaw angle
  commanded (type mask bit 4 set, HOLD and TRAVEL) ``YAW_GAIN *
  wrap(yaw(q) - psi)``, limited to ``YAW_RATE_LIMIT_DEG_S``; with the yaw
  left to the vehicle (VEHICLE, bit 4 clear) the body yaw rate given (FRD,
  clockwise +, so the same sign).
- **thrust**: ``round(thrust * 60000)`` counts (`protocol.thrust`; the
  firmware's cap, cflib's "full").

This is the mapping the emulator's MAVLink face applies to a
SET_ATTITUDE_TARGET (``sitl/px4/setpoint_bridge.py``, same gain and limit),
so a mission flies the same over either link; ``tests/flight/
test_legacy_setpoint.py`` checks both against each other and a closed form.
Pure: no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from offboard.guidance.step import Setpoint
from protocol.enums import AttitudeTargetMask
from protocol.frames import wrap_pi, yaw_ned_from_yaw_world
from protocol.thrust import legacy_thrust_from_normalized

YAW_GAIN = 2.0
"""Yaw rate asked for per radian of yaw error, 1/s."""
YAW_RATE_LIMIT_DEG_S = 120.0
"""Bound on the yaw rate asked for, deg/s."""
_IGNORE_YAW_RATE = int(AttitudeTargetMask.BODY_YAW_RATE_IGNORE)


@dataclass(frozen=True)
class CflibSetpoint:
    """The arguments of ``Commander.send_setpoint``, in cflib's user signs.

    Attributes:
        roll_deg: deg, + right side down.
        pitch_deg: deg, + nose down (cflib sends minus this on the wire).
        yaw_rate_deg_s: deg/s, + clockwise seen from above.
        thrust: counts, 0 ... 60000 (< 1000 is motors off on a CF2).
    """

    roll_deg: float
    pitch_deg: float
    yaw_rate_deg_s: float
    thrust: int


ZERO = CflibSetpoint(0.0, 0.0, 0.0, 0)
"""Level, no yaw rate, motors off: the thrust-lock release, the idle."""


def thrust_axis_ned(q_ned_frd: Sequence[float]) -> tuple[float, float, float]:
    """The body z axis (FRD, down when level) of ``q = [w, x, y, z]`` in NED."""
    w, x, y, z = (float(c) for c in q_ned_frd)
    return (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))


def yaw_ned_of(q_ned_frd: Sequence[float]) -> float:
    """The ZYX Euler yaw of ``q_ned_frd``, rad, clockwise from North."""
    w, x, y, z = (float(c) for c in q_ned_frd)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def tilt_at_yaw(q_ned_frd: Sequence[float], yaw_ned: float) -> tuple[float, float]:
    """NED roll and pitch (rad) that point the body z axis of ``q`` at ``yaw_ned``.

    Raises:
        ValueError: ``q`` is not a finite unit quaternion.
    """
    norm = math.sqrt(sum(float(c) ** 2 for c in q_ned_frd))
    if not (math.isfinite(norm) and abs(norm - 1.0) < 1e-3):
        raise ValueError(f"q_ned_frd = {list(q_ned_frd)}: expected a unit quaternion")
    zx, zy, zz = thrust_axis_ned(q_ned_frd)
    c, s = math.cos(yaw_ned), math.sin(yaw_ned)
    hx, hy = c * zx + s * zy, -s * zx + c * zy
    return math.asin(max(-1.0, min(1.0, -hy))), math.atan2(hx, zz)


def yaw_rate_deg_s(sp: Setpoint, yaw_ned: float) -> float:
    """The yaw rate that holds the setpoint's yaw (or its body yaw rate), deg/s."""
    if not int(sp.type_mask) & _IGNORE_YAW_RATE:
        return math.degrees(float(sp.body_yaw_rate_frd))
    error = wrap_pi(yaw_ned_of(sp.q_ned_frd) - yaw_ned)
    limit = YAW_RATE_LIMIT_DEG_S
    return max(-limit, min(limit, math.degrees(YAW_GAIN * error)))


def cflib_setpoint(sp: Setpoint, yaw_world: float) -> CflibSetpoint:
    """The cflib setpoint for ``sp`` on a vehicle at world yaw ``yaw_world`` (rad).

    Raises:
        ValueError: a non-finite yaw, rate or thrust, or ``q`` not a unit
            quaternion (nothing must be sent then).
    """
    if not math.isfinite(yaw_world):
        raise ValueError(f"vehicle yaw = {yaw_world!r}: expected a finite rad")
    yaw_ned = yaw_ned_from_yaw_world(yaw_world)
    roll, pitch_ned = tilt_at_yaw(sp.q_ned_frd, yaw_ned)
    rate = yaw_rate_deg_s(sp, yaw_ned)
    if not math.isfinite(rate):
        raise ValueError(f"yaw rate = {rate!r}: expected finite deg/s")
    thrust = legacy_thrust_from_normalized(sp.thrust)  # ValueError for NaN
    return CflibSetpoint(math.degrees(roll), -math.degrees(pitch_ned), rate, thrust)
