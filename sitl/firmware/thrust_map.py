"""Motor command -> thrust and yaw torque of one motor.

Two maps, chosen by the profile's ``[motors].thrust_model``:

- ``"table"`` (cf1-2014, THESIS Table 3.1): piecewise linear through the
  per-motor table points (the thesis' total thrust / 4). Below the first
  point (u = 10001, where the thesis has no data and the 2014 firmware
  never sends a running command from the setpoint alone) the map is linear
  to 0 N at u = 0; above the last point (u = 60000) it continues the last
  segment's slope up to ``command_max``. Continuous and increasing.
- ``"quadratic"`` (cf21, FÖRSTER): F = a u^2 + b u + c for u >= 1, and
  0 N at u = 0 (a stopped motor; the quadratic's constant c = 0.55 mN is the
  thrust of a barely running one).

The yaw reaction torque of a motor is ``torque_per_thrust_m · F`` along
body +z for a clockwise propeller (seen from above) and along -z for a
counter-clockwise one (`sitl.firmware.mixer.MotorLayout.spin`).

Commands are counts (0 ... 65535), thrusts N, torques N m.
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Callable

from sitl.profile import Profile, ThrustMap

ThrustFunction = Callable[[float], float]
"""Per-motor command (counts) -> thrust (N)."""


@functools.lru_cache(maxsize=32)
def thrust_function(thrust_map: ThrustMap) -> ThrustFunction:
    """The per-motor command -> thrust function of ``thrust_map``.

    Args:
        thrust_map: the profile's map.

    Returns:
        A function of the command u (counts, clipped to [0, command_max])
        giving the steady-state thrust of one motor, N.
    """
    if thrust_map.model == "quadratic":
        return _quadratic(thrust_map)
    return _table(thrust_map)


def _quadratic(thrust_map: ThrustMap) -> ThrustFunction:
    a, b, c = thrust_map.quadratic_n
    u_max = float(thrust_map.command_max)

    def thrust_n(u: float) -> float:
        if u <= 0.0:
            return 0.0
        if u > u_max:
            u = u_max
        return (a * u + b) * u + c

    return thrust_n


@functools.lru_cache(maxsize=32)
def _table_segments(
    thrust_map: ThrustMap,
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """The table map's knots (counts), values (N) and slopes (N per count)."""
    u_max = float(thrust_map.command_max)
    points = list(zip(thrust_map.table_command, thrust_map.table_thrust_n, strict=True))
    (u_n1, f_n1), (u_n, f_n) = points[-2], points[-1]
    if u_max > u_n:  # extend the last segment to command_max
        points.append((u_max, f_n + (f_n - f_n1) / (u_n - u_n1) * (u_max - u_n)))
    points.insert(0, (0.0, 0.0))
    knots = tuple(u for u, _ in points)
    values = tuple(f for _, f in points)
    slopes = tuple(
        (f1 - f0) / (u1 - u0)
        for (u0, f0), (u1, f1) in zip(points, points[1:], strict=False)
    )
    return knots, values, slopes


def _table(thrust_map: ThrustMap) -> ThrustFunction:
    u_max = float(thrust_map.command_max)
    knots, values, slopes = _table_segments(thrust_map)
    last = len(slopes) - 1

    def thrust_n(u: float) -> float:
        if u <= 0.0:
            return 0.0
        if u >= u_max:
            u = u_max
        i = bisect.bisect_right(knots, u) - 1
        if i > last:
            i = last
        return values[i] + slopes[i] * (u - knots[i])

    return thrust_n


def command_for_thrust(thrust_map: ThrustMap, thrust_n: float) -> float:
    """The per-motor command giving ``thrust_n`` in steady state.

    Args:
        thrust_map: the profile's map.
        thrust_n: thrust of one motor, N, within the map's range.

    Returns:
        The command u, counts (a float: the exact inverse, not rounded; on
        the table map, the segment's line solved).

    Raises:
        ValueError: ``thrust_n`` is outside [0, thrust at command_max].
    """
    f = thrust_function(thrust_map)
    u_max = float(thrust_map.command_max)
    if not 0.0 <= thrust_n <= f(u_max):
        raise ValueError(f"thrust {thrust_n} N is outside [0, {f(u_max)}] N")
    if thrust_map.model == "quadratic":
        a, b, c = thrust_map.quadratic_n
        if thrust_n <= c:
            return 0.0
        return (-b + math.sqrt(b * b - 4.0 * a * (c - thrust_n))) / (2.0 * a)
    knots, values, slopes = _table_segments(thrust_map)  # increasing: invert
    i = min(bisect.bisect_right(values, thrust_n) - 1, len(slopes) - 1)
    return min(knots[i] + (thrust_n - values[i]) / slopes[i], u_max)


def hover_command(profile: Profile) -> float:
    """The equal-motor command whose four thrusts balance the weight.

    Args:
        profile: the vehicle.

    Returns:
        u such that 4 F(u) = m g, counts (float; cf21 about 38 200,
        cf1-2014 about 44 880).
    """
    return command_for_thrust(profile.thrust_map, profile.weight_n / 4.0)


def yaw_torque_n_m(thrust_map: ThrustMap, thrust_n: float, spin: int) -> float:
    """Yaw reaction torque of one motor about body +z, N m.

    Args:
        thrust_map: the profile's map (its ``torque_per_thrust_m``).
        thrust_n: the motor's thrust, N.
        spin: +1 for a clockwise propeller seen from above (torque +z),
            -1 for counter-clockwise (torque -z).
    """
    return spin * thrust_map.torque_per_thrust_m * thrust_n
