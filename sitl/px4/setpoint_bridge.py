"""MAVLink attitude targets -> the legacy setpoint a Crazyflie receives.

``SET_ATTITUDE_TARGET`` carries ``q`` (LOCAL_NED -> BODY_FRD, [w, x, y, z]),
body rates (FRD, rad/s), a type mask and normalized collective thrust. A
Crazyflie takes the legacy CRTP RPYT packet: roll (deg), pitch (deg), yaw
rate (deg/s) and a uint16 thrust. The mapping, exactly:

- roll, pitch: the ZYX Euler angles of ``q`` in NED/FRD, in degrees, 1:1
  onto the packet fields: NED roll (right side down +) is the packet's
  roll and NED pitch (nose up +) is its legacy pitch (nose up +)
  (``shared/notes/crazyflie.md`` §7).
- yaw rate: the packet's yaw field is clockwise-positive seen from above,
  the sign of the NED yaw rate. With the body yaw rate in use (type-mask
  bit 4 clear) it is ``degrees(body_yaw_rate)``; with it ignored (mask 7,
  the usual attitude + thrust) the target yaw is tracked by the bridge:
  ``YAW_GAIN * wrap(yaw_target - yaw)``, limited to ``YAW_RATE_LIMIT``.
  A Crazyflie has no absolute-yaw input in this packet, so something
  on the client side must turn a yaw angle into a rate; this is it.
- thrust: ``u = round(thrust * 60000)`` (``protocol.thrust``), so 0 .. 1
  spans the firmware's 0 .. 60000 range; the firmware then applies its
  own threshold, cap and thrust lock.

Validation before anything reaches the controller (a rejection names the
field, the value and what was expected): finite values, ``| |q| - 1 |
<= 1e-3``, ``0 <= thrust <= 1``, only known type-mask bits, attitude and
thrust not ignored (a legacy packet needs both).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from protocol.enums import AttitudeTargetMask
from protocol.frames import wrap_pi
from protocol.quaternion import euler_zyx_from_q
from protocol.thrust import legacy_thrust_from_normalized
from sitl.firmware.commander import LegacySetpoint

YAW_GAIN = 2.0
"""1/s: yaw rate commanded per radian of yaw error when only yaw is given."""
YAW_RATE_LIMIT = math.radians(120.0)
"""rad/s: bound on the yaw rate the bridge asks for."""
Q_NORM_TOLERANCE = 1e-3
"""ArduCopter's tolerance on the quaternion norm."""

# The type-mask bits the bridge tests, as plain ints (every setpoint tests them).
IGNORE_ROLL_RATE = int(AttitudeTargetMask.BODY_ROLL_RATE_IGNORE)
IGNORE_PITCH_RATE = int(AttitudeTargetMask.BODY_PITCH_RATE_IGNORE)
IGNORE_YAW_RATE = int(AttitudeTargetMask.BODY_YAW_RATE_IGNORE)
IGNORE_THRUST = int(AttitudeTargetMask.THROTTLE_IGNORE)
IGNORE_ATTITUDE = int(AttitudeTargetMask.ATTITUDE_IGNORE)
KNOWN_MASK_BITS = (
    IGNORE_ROLL_RATE | IGNORE_PITCH_RATE | IGNORE_YAW_RATE | IGNORE_THRUST
) | IGNORE_ATTITUDE
"""Every bit but ``THRUST_BODY_SET`` (32): thrust is collective, not a vector."""


class SetpointRejected(ValueError):
    """An attitude target that must not reach the controller; says why."""


@dataclass(frozen=True)
class AttitudeTarget:
    """The fields of SET_ATTITUDE_TARGET the bridge uses (NED/FRD, SI)."""

    q_ned_frd: Sequence[float]
    body_rates_frd: Sequence[float]
    thrust: float
    type_mask: int


def validate(target: AttitudeTarget) -> None:
    """Raise `SetpointRejected` naming the first bad field."""
    mask = target.type_mask
    if mask & ~KNOWN_MASK_BITS:
        raise SetpointRejected(
            f"type_mask = {mask}: expected only bits 1, 2, 4, 64, 128 "
            "(thrust_body, bit 32, is not supported)"
        )
    if mask & IGNORE_ATTITUDE or mask & IGNORE_THRUST:
        raise SetpointRejected(
            f"type_mask = {mask}: expected attitude and thrust in use (a Crazyflie "
            "legacy setpoint needs both)"
        )
    fields = {"q": target.q_ned_frd, "body rates": target.body_rates_frd}
    for name, values in fields.items():
        if not all(math.isfinite(v) for v in values):
            raise SetpointRejected(f"{name} = {list(values)}: expected finite numbers")
    if not math.isfinite(target.thrust):
        raise SetpointRejected(f"thrust = {target.thrust}: expected a finite number")
    norm = math.sqrt(sum(c * c for c in target.q_ned_frd))
    if abs(norm - 1.0) > Q_NORM_TOLERANCE:
        raise SetpointRejected(
            f"q norm {norm:.6f}: expected a unit quaternion (within "
            f"{Q_NORM_TOLERANCE}), q = {list(target.q_ned_frd)}"
        )
    if not 0.0 <= target.thrust <= 1.0:
        raise SetpointRejected(f"thrust = {target.thrust}: expected 0 <= thrust <= 1")


def legacy_setpoint(target: AttitudeTarget, yaw_ned: float) -> LegacySetpoint:
    """The validated ``target`` as a legacy packet, at the vehicle's yaw (rad)."""
    validate(target)
    roll, pitch, yaw_target = euler_zyx_from_q(target.q_ned_frd)
    if target.type_mask & IGNORE_YAW_RATE:
        error = wrap_pi(yaw_target - yaw_ned)
        rate = max(-YAW_RATE_LIMIT, min(YAW_RATE_LIMIT, YAW_GAIN * error))
    else:
        rate = float(target.body_rates_frd[2])
    return LegacySetpoint(
        roll_deg=math.degrees(roll),
        pitch_deg=math.degrees(pitch),
        yaw_rate_deg_s=math.degrees(rate),
        thrust=legacy_thrust_from_normalized(target.thrust),
    )
