"""Power distribution: control outputs -> four motor commands, and the layouts.

Inputs are the firmware's control outputs: ``thrust`` (counts, the setpoint
thrust passed through), ``roll`` and ``pitch`` (int16 counts; roll > 0 =
right side down, pitch > 0 = legacy nose up) and ``yaw`` (int16 counts,
**already negated**: the firmware's control.yaw = -yaw PID output, so
yaw > 0 asks for a clockwise, negative-z, yaw torque). Outputs are motor
commands M1..M4, counts in [0, 65535].

Layouts, body frame FLU, seen from above (CW/CCW = propeller spin; a CW
propeller's reaction torque on the body is +z, a CCW one's -z):

=====  =====================  =====  ==================================
motor  X (CF2.x, FW §9)       spin   "+" (CF1.0, FW-2014, assumed below)
=====  =====================  =====  ==================================
M1     front-right (+a, -a)   CCW    front (+L, 0)
M2     back-right  (-a, -a)   CW     right (0, -L)
M3     back-left   (-a, +a)   CCW    back  (-L, 0)
M4     front-left  (+a, +a)   CW     left  (0, +L)
=====  =====================  =====  ==================================

with L the arm length and a = L/√2. The "+" positions and spins are not
stated by a source; they are the ones that make the FW-2014 "+" mixer
(M1 = T + p + y, M2 = T - r - y, M3 = T - p + y, M4 = T + r - y) give the
documented signs: +pitch (nose up) raises the front motor M1, +roll (right
side down) raises the left motor M4, and +yaw (clockwise request) raises
M1 and M3, which must therefore spin CCW. They are the X layout turned by
45°, motor for motor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

UINT16_MAX = 65535
"""Largest motor command, counts."""


@dataclass(frozen=True)
class MotorLayout:
    """Where the motors are and which way they spin.

    Attributes:
        positions_m: (x, y) of M1..M4 in the body frame FLU, m (z = 0).
        spins: +1 for a clockwise propeller seen from above (yaw reaction
            torque +z), -1 for counter-clockwise (-z), for M1..M4.
    """

    positions_m: tuple[tuple[float, float], ...]
    spins: tuple[int, int, int, int]


def motor_layout(configuration: str, arm_m: float) -> MotorLayout:
    """The layout of a "plus" or "x" quadrotor with arm length ``arm_m`` (m)."""
    spins = (-1, 1, -1, 1)  # M1 CCW, M2 CW, M3 CCW, M4 CW
    if configuration == "x":
        a = arm_m / math.sqrt(2.0)
        return MotorLayout(((a, -a), (-a, -a), (-a, a), (a, a)), spins)
    if configuration == "plus":
        L = arm_m
        return MotorLayout(((L, 0.0), (0.0, -L), (-L, 0.0), (0.0, L)), spins)
    raise ValueError(f"configuration = {configuration!r}: expected 'plus' or 'x'")


def mix_plus_2014(
    thrust: float, roll: int, pitch: int, yaw: int, idle: int
) -> tuple[int, int, int, int]:
    """FW-2014 "+" mixer: each motor clipped to [0, 65535], then the idle floor.

    Args:
        thrust: setpoint thrust, counts.
        roll: roll rate-loop output, counts (> 0: right side down).
        pitch: pitch rate-loop output, counts (> 0: nose up, legacy).
        yaw: negated yaw rate-loop output, counts.
        idle: idle floor, counts (0 in FW-2014).

    Returns:
        Motor commands M1..M4, counts in [idle, 65535].
    """
    t = int(thrust)
    return (
        _clip(t + pitch + yaw, idle),
        _clip(t - roll - yaw, idle),
        _clip(t - pitch + yaw, idle),
        _clip(t + roll - yaw, idle),
    )


def mix_x_legacy(
    thrust: float, roll: int, pitch: int, yaw: int, idle: int
) -> tuple[int, int, int, int]:
    """Current legacy X mixer with the cap rule (FW since 2022.12).

    Roll and pitch are halved with truncation toward zero; each motor is
    ``int(T -+ r -+ p -+ y)``. Then, if the largest motor exceeds 65535, the
    excess is subtracted from all four (the torque differential survives,
    total thrust gives way); finally each motor is floored at ``idle``.

    Args:
        thrust: setpoint thrust, counts (<= 60000).
        roll: roll rate-loop output, counts (> 0: right side down).
        pitch: pitch rate-loop output, counts (> 0: nose up, legacy).
        yaw: negated yaw rate-loop output, counts.
        idle: idle floor, counts (0 for the brushed CF2).

    Returns:
        Motor commands M1..M4, counts in [idle, 65535].
    """
    r = int(roll / 2)
    p = int(pitch / 2)
    m1 = int(thrust - r + p + yaw)
    m2 = int(thrust - r - p - yaw)
    m3 = int(thrust + r - p + yaw)
    m4 = int(thrust + r + p - yaw)
    excess = max(m1, m2, m3, m4) - UINT16_MAX
    if excess > 0:
        m1 -= excess
        m2 -= excess
        m3 -= excess
        m4 -= excess
    return (
        m1 if m1 > idle else idle,
        m2 if m2 > idle else idle,
        m3 if m3 > idle else idle,
        m4 if m4 > idle else idle,
    )


def _clip(m: int, idle: int) -> int:
    return idle if m < idle else UINT16_MAX if m > UINT16_MAX else m
