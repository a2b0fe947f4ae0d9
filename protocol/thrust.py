"""The thrust convention, from MAVLink setpoint to Crazyflie thrust command.

End to end:

1. **On the wire.** ``SET_ATTITUDE_TARGET.thrust`` (and the vehicle's echo in
   ``ATTITUDE_TARGET``) is normalized collective thrust, dimensionless, in
   [0, 1] (mavlink.md §1; −1 .. 1 is for vehicles with reverse thrust, which a
   quadrotor is not). It is raw collective thrust as PX4 reads it, not
   ArduCopter's default climb-rate demand (0.5 = hold altitude). Its direction
   is body up: PX4 turns it into ``thrust_body = (0, 0, −thrust)`` in FRD,
   which is +z in FLU.
2. **On the vehicle.** This project maps it linearly onto the Crazyflie
   legacy RPYT thrust command, ``u = round(thrust * 60000)``, so
   ``thrust = u / 60000``. 60000 is both the firmware's cap
   (``thrust = min(raw, 60000)``) and cflib's "full" (crazyflie.md §7, §11);
   ``thrust = 1`` is therefore full power, and the cap makes anything above
   it on the uint16 wire the same as 60000.
3. **Firmware dead zone.** The current firmware treats ``u < 1000``
   (normalized below 1/60) as motors off with the PIDs reset; the 2014 (CF1.0)
   firmware did so for ``u <= 10000`` (normalized 1/6 and below). This module
   does not model that: it is the vehicle's behaviour, not the convention.
4. **Newtons.** The map from thrust in N to ``u`` is per vehicle (a thrust
   map such as the thesis' CF1.0 fit ``u = −209780 F² + 263090 F + 2870``,
   crazyflie.md §11, with F the total thrust in N). It lives with the vehicle
   model and with the guidance service's vehicle parameters, not here; hover
   thrust is vehicle dependent (about 0.74 for a 19 g CF1.0).

Rounding is Python's ``round`` (half to even), so ``u / 60000`` round-trips
exactly for every ``u`` in [0, 60000].
"""

from __future__ import annotations

import math
import operator

LEGACY_THRUST_FULL = 60000
"""Legacy thrust command for normalized thrust 1: the firmware cap, cflib's full."""

LEGACY_THRUST_WIRE_MAX = 0xFFFF
"""Largest value of the uint16 thrust field of the legacy RPYT packet."""


def legacy_thrust_from_normalized(t: float) -> int:
    """Convert normalized collective thrust to the legacy thrust command.

    Args:
        t: Normalized collective thrust, dimensionless; values outside [0, 1]
            (including ±inf) are clipped, so the result is in [0, 60000].

    Returns:
        ``u = round(clip(t, 0, 1) * 60000)``, the uint16 command.

    Raises:
        ValueError: If ``t`` is NaN.
    """
    t = float(t)
    if math.isnan(t):
        raise ValueError(f"normalized thrust is NaN: {t!r}")
    return round(min(max(t, 0.0), 1.0) * LEGACY_THRUST_FULL)


def normalized_from_legacy_thrust(u: int) -> float:
    """Convert a legacy thrust command to normalized collective thrust.

    Args:
        u: Legacy thrust command, an integer on the uint16 wire, [0, 65535];
            values above 60000 saturate like the firmware's cap.

    Returns:
        ``min(u, 60000) / 60000``, dimensionless in [0, 1].

    Raises:
        TypeError: If ``u`` is not an integer.
        ValueError: If ``u`` is outside [0, 65535].
    """
    u = operator.index(u)
    if not 0 <= u <= LEGACY_THRUST_WIRE_MAX:
        raise ValueError(f"legacy thrust {u} is outside [0, {LEGACY_THRUST_WIRE_MAX}]")
    return min(u, LEGACY_THRUST_FULL) / LEGACY_THRUST_FULL
