"""From a commanded thrust vector to an attitude setpoint (thesis §3.6).

The tracking controller asks for a specific force ``U`` (world frame, x and
y horizontal, z up, m/s^2). The vehicle's thrust acts along its body z
axis, so the attitude must put body z along ``U``; the yaw about that axis
is free and chosen by a `YawMode`.

Angles (the thesis' and this module's): the world/FLU attitude is
``R = Rz(alpha) Ry(beta) Rx(gamma)`` with ``alpha`` yaw, ``beta`` pitch and
``gamma`` roll, body FLU into world, all in rad. Yaw is counter-clockwise
from world +x seen from above; positive pitch about body +y (left) tilts
the thrust towards body +x, i.e. **nose down**; positive roll about body +x
tilts it towards body -y, i.e. **right side down**. In MAVLink's NED/FRD
Euler angles (`protocol.frames`): ``roll_ned = gamma``,
``pitch_ned = -beta`` (nose up is positive there) and
``yaw_ned = pi/2 - alpha``. So thrust tilted towards world +x (East) at
``alpha = 0`` (facing East) is a positive thesis pitch and a negative NED
pitch, at NED yaw +pi/2.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from protocol.enums import TYPE_MASK_ATTITUDE, TYPE_MASK_YAW_RATE  # also read from here
from protocol.frames import q_ned_frd_from_q_world_flu, wrap_pi, yaw_ned_from_yaw_world
from protocol.quaternion import q_from_euler_zyx

FloatArray = NDArray[np.float64]

MIN_TRAVEL_SPEED = 0.1
"""Horizontal reference speed below which TRAVEL keeps its yaw, m/s."""


class YawMode(enum.Enum):
    """How the free yaw about the thrust axis is chosen."""

    HOLD = "hold"
    """A constant world yaw, given (thesis: "fix the heading")."""
    TRAVEL = "travel"
    """Face the horizontal reference velocity; hold the yaw when slow."""
    VEHICLE = "vehicle"
    """Leave yaw to the vehicle: roll and pitch at its current yaw, and a
    zero body yaw rate instead of a yaw angle."""


@dataclass(frozen=True, eq=False)
class AttitudeCommand:
    """An attitude + thrust setpoint, ready for SET_ATTITUDE_TARGET.

    Attributes:
        q_ned_frd: attitude, body FRD into NED, ``[w, x, y, z]``, (4,), unit,
            ``w >= 0`` (MAVLink ``q``).
        roll: thesis ``gamma``, world/FLU, rad (right side down positive).
        pitch: thesis ``beta``, world/FLU, rad (nose down positive).
        yaw: thesis ``alpha``, world, rad in (-pi, pi], counter-clockwise
            from world +x (East).
        yaw_ned: the same yaw in NED, rad in (-pi, pi], clockwise from North.
        thrust_n: total thrust, N: ``mass * |U|``.
        body_yaw_rate_frd: commanded body yaw rate about FRD z, rad/s, or
            None when the yaw angle is commanded instead.
        type_mask: SET_ATTITUDE_TARGET ``type_mask`` (set bits = ignore).
    """

    q_ned_frd: FloatArray
    roll: float
    pitch: float
    yaw: float
    yaw_ned: float
    thrust_n: float
    body_yaw_rate_frd: float | None
    type_mask: int

    def __post_init__(self) -> None:
        q = np.array(self.q_ned_frd, dtype=float)
        if q.shape != (4,) or abs(float(np.linalg.norm(q)) - 1.0) > 1e-9:
            raise ValueError(f"q_ned_frd = {q.tolist()}: expected a unit (4,) array")
        q.flags.writeable = False
        object.__setattr__(self, "q_ned_frd", q)


def _unit(u_world: ArrayLike) -> FloatArray:
    """Return ``u_world / |u_world|``, or raise for a zero or bad vector.

    Raises:
        ValueError: If ``u_world`` is not a finite, nonzero (3,) vector.
    """
    u = np.asarray(u_world, dtype=float)
    if u.shape != (3,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u_world = {u.tolist()}: expected a finite (3,) vector")
    norm = float(np.linalg.norm(u))
    if norm == 0.0:
        raise ValueError("u_world = [0, 0, 0]: a zero thrust has no direction")
    return u / norm


def attitude_from_thrust(u_world: ArrayLike, yaw: float) -> tuple[float, float]:
    """Roll and pitch that put body z along ``U`` at a given yaw (eqs. 3.17, 3.20).

    With ``u = U / |U|``:

        gamma = asin(u_x sin(alpha) - u_y cos(alpha))             (3.17)
        beta = atan2(u_x cos(alpha) + u_y sin(alpha), u_z)       (3.20)

    so that ``Rz(alpha) Ry(beta) Rx(gamma) (0, 0, 1) = u``. This holds for
    every nonzero ``U`` (``cos(gamma) >= 0`` keeps 3.20's quadrant right),
    not only inside the pointing cone. The mass does not enter: it scales
    the thrust, not the direction.

    Args:
        u_world: commanded specific force ``U``, world frame (z up), any
            positive scale (m/s^2 or N), (3,).
        yaw: thesis ``alpha``, world yaw, rad.

    Returns:
        ``(roll, pitch)``: thesis ``gamma`` and ``beta``, world/FLU, rad;
        roll in [-pi/2, pi/2], pitch in (-pi, pi].

    Raises:
        ValueError: If ``u_world`` is zero or not a finite (3,) vector.
    """
    ux, uy, uz = (float(c) for c in _unit(u_world))
    sa, ca = math.sin(yaw), math.cos(yaw)
    roll = math.asin(min(1.0, max(-1.0, ux * sa - uy * ca)))
    pitch = math.atan2(ux * ca + uy * sa, uz)
    return roll, pitch


def travel_yaw(ref_vel: ArrayLike, previous_yaw: float) -> float:
    """World yaw facing the horizontal reference velocity.

    Args:
        ref_vel: reference velocity, world frame, m/s, (3,); z is ignored.
        previous_yaw: yaw to keep when the horizontal speed is below
            `MIN_TRAVEL_SPEED`, world, rad.

    Returns:
        ``atan2(v_y, v_x)``, or ``previous_yaw`` when slow; world, rad,
        wrapped to (-pi, pi].

    Raises:
        ValueError: If ``ref_vel`` is not a finite (3,) vector.
    """
    v = np.asarray(ref_vel, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"ref_vel = {v.tolist()}: expected a finite (3,) vector")
    if math.hypot(v[0], v[1]) < MIN_TRAVEL_SPEED:
        return wrap_pi(previous_yaw)
    return wrap_pi(math.atan2(v[1], v[0]))


def attitude_command(
    u_world: ArrayLike,
    mode: YawMode,
    yaw_target: float,
    current_yaw: float,
    ref_vel: ArrayLike,
    mass: float,
) -> AttitudeCommand:
    """The attitude + thrust setpoint for ``U`` under a yaw mode.

    - HOLD: yaw ``yaw_target``; mask 7 (attitude + thrust).
    - TRAVEL: yaw `travel_yaw` ``(ref_vel, yaw_target)``: ``yaw_target`` is
      the yaw kept below `MIN_TRAVEL_SPEED`, normally the previous command's
      yaw (`AttitudeCommander` remembers it); mask 7.
    - VEHICLE: roll and pitch at ``current_yaw`` (thesis: "letting the
      onboard controller stabilize the yaw rate"), body yaw rate 0, mask 3;
      the quaternion's yaw is ``current_yaw`` and is ignored by a vehicle
      honouring the yaw rate.

    The quaternion is ``q_from_euler_zyx(roll, pitch, yaw)`` (world/FLU)
    through `protocol.frames.q_ned_frd_from_q_world_flu`, sign chosen with
    ``w >= 0``.

    Args:
        u_world: commanded specific force ``U``, world frame, m/s^2, (3,),
            nonzero (normally inside the tracking envelope).
        mode: how yaw is chosen.
        yaw_target: HOLD yaw, or TRAVEL's fallback yaw, world, rad; unused
            by VEHICLE.
        current_yaw: the vehicle's estimated yaw, world, rad; used by
            VEHICLE only.
        ref_vel: reference velocity, world, m/s, (3,); used by TRAVEL only.
        mass: vehicle mass, kg (> 0).

    Returns:
        The setpoint.

    Raises:
        ValueError: If ``U`` is zero or not finite, ``mass`` is not
            positive, or a yaw is not finite.
    """
    if not (math.isfinite(mass) and mass > 0):
        raise ValueError(f"mass = {mass!r}: expected > 0 kg")
    if not (math.isfinite(yaw_target) and math.isfinite(current_yaw)):
        raise ValueError(f"yaws {yaw_target!r}, {current_yaw!r}: expected finite rad")
    if mode is YawMode.HOLD:
        yaw = wrap_pi(yaw_target)
    elif mode is YawMode.TRAVEL:
        yaw = travel_yaw(ref_vel, yaw_target)
    else:
        yaw = wrap_pi(current_yaw)
    roll, pitch = attitude_from_thrust(u_world, yaw)
    q = q_ned_frd_from_q_world_flu(q_from_euler_zyx(roll, pitch, yaw))
    q = -q if q[0] < 0 else q
    vehicle = mode is YawMode.VEHICLE
    return AttitudeCommand(
        q_ned_frd=q / np.linalg.norm(q),
        roll=roll,
        pitch=pitch,
        yaw=yaw,
        yaw_ned=yaw_ned_from_yaw_world(yaw),
        thrust_n=mass * float(np.linalg.norm(np.asarray(u_world, dtype=float))),
        body_yaw_rate_frd=0.0 if vehicle else None,
        type_mask=TYPE_MASK_YAW_RATE if vehicle else TYPE_MASK_ATTITUDE,
    )


class AttitudeCommander:
    """`attitude_command` with TRAVEL's remembered yaw.

    Args:
        mode: how yaw is chosen.
        mass: vehicle mass, kg.
        yaw_hold: HOLD's yaw, world, rad; for TRAVEL the yaw kept until the
            reference first moves faster than `MIN_TRAVEL_SPEED` (None: the
            vehicle's yaw at the first call).
    """

    def __init__(self, mode: YawMode, mass: float, yaw_hold: float | None = None):
        if mode is YawMode.HOLD and yaw_hold is None:
            raise ValueError("yaw_hold = None: HOLD needs a yaw in rad")
        self.mode = mode
        self.mass = mass
        self._yaw = yaw_hold

    def command(
        self, u_world: ArrayLike, current_yaw: float, ref_vel: ArrayLike
    ) -> AttitudeCommand:
        """The setpoint for ``U`` now; TRAVEL remembers the yaw it returns.

        Args:
            u_world: commanded specific force ``U``, world frame, m/s^2, (3,).
            current_yaw: the vehicle's estimated yaw, world, rad.
            ref_vel: reference velocity, world, m/s, (3,).

        Returns:
            The setpoint (see `attitude_command`).
        """
        target = current_yaw if self._yaw is None else self._yaw
        cmd = attitude_command(
            u_world, self.mode, target, current_yaw, ref_vel, self.mass
        )
        if self.mode is YawMode.TRAVEL:
            self._yaw = cmd.yaw
        return cmd
