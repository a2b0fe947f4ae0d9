"""The project's frames and the conversions between them.

Four frames, all right-handed:

- **world**: the planner's frame, x East, y North, z Up (ENU); gravity is
  ``(0, 0, -9.81)`` m/s².
- **NED**: MAVLink ``MAV_FRAME_LOCAL_NED``, x North, y East, z Down, same
  origin as world.
- **FLU**: the Crazyflie body frame, x forward, y left, z up (crazyflie.md §1).
- **FRD**: MAVLink's body frame ``MAV_FRAME_BODY_FRD``, x forward, y right,
  z down.

Names read ``<to>_from_<from>``. World ↔ NED swaps x and y and negates z;
FLU ↔ FRD negates y and z. Both are proper rotations (by π about
``(1, 1, 0)/√2`` and about x), so the same functions convert positions,
velocities, accelerations, forces and angular velocities alike.

Attitudes: ``q_world_flu`` rotates body-FLU vectors into world vectors and
``q_ned_frd`` rotates body-FRD vectors into NED (the quaternion of MAVLink
``ATTITUDE_QUATERNION`` and ``SET_ATTITUDE_TARGET``). From
``v_ned = M_ned←world · R_world←flu · M_flu←frd · v_frd``,

    q_ned_frd = Q_NED_FROM_WORLD ⊗ q_world_flu ⊗ Q_FLU_FROM_FRD

(mavlink.md §1: not a sign flip of z). In Euler angles (ZYX, rad) that is
roll_ned = roll_world, pitch_ned = −pitch_world, yaw_ned = π/2 − yaw_world:
a vehicle facing East (world yaw 0) has NED yaw +π/2; nose up is a negative
rotation about FLU +y but positive NED pitch; right side down is positive
roll in both. Yaws are wrapped to (−π, π] by `wrap_pi`, defined in
`protocol.quaternion` and importable from here too.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from protocol.quaternion import q_conjugate, q_multiply, wrap_pi

__all__ = [
    "GRAVITY_M_S2",
    "GRAVITY_WORLD",
    "Q_FLU_FROM_FRD",
    "Q_NED_FROM_WORLD",
    "R_FRD_FROM_FLU",
    "R_NED_FROM_WORLD",
    "flu_from_frd",
    "frd_from_flu",
    "ned_from_world",
    "q_ned_frd_from_q_world_flu",
    "q_world_flu_from_q_ned_frd",
    "world_from_ned",
    "wrap_pi",
    "yaw_ned_from_yaw_world",
    "yaw_world_from_yaw_ned",
]

FloatArray = NDArray[np.float64]

_SQRT_HALF = math.sqrt(0.5)

R_NED_FROM_WORLD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""``v_ned = R_NED_FROM_WORLD @ v_world``; symmetric and its own inverse."""

R_FRD_FROM_FLU = np.diag([1.0, -1.0, -1.0])
"""``v_frd = R_FRD_FROM_FLU @ v_flu``; symmetric and its own inverse."""

GRAVITY_M_S2 = 9.81
"""Gravity as the whole project uses it (planner, guidance, SITL), m/s^2."""

GRAVITY_WORLD = np.array([0.0, 0.0, -GRAVITY_M_S2])
"""Gravity in the world frame (z up), m/s^2; read-only."""
GRAVITY_WORLD.setflags(write=False)

Q_NED_FROM_WORLD = np.array([0.0, _SQRT_HALF, _SQRT_HALF, 0.0])
"""Quaternion of R_NED_FROM_WORLD: π about ``(1, 1, 0)/√2``."""

Q_FLU_FROM_FRD = np.array([0.0, -1.0, 0.0, 0.0])
"""Quaternion of R_FRD_FROM_FLU (π about x), sign chosen so that the level,
East-facing world attitude ``[1, 0, 0, 0]`` maps to NED ``[√½, 0, 0, √½]``
(w > 0) rather than its negative."""


def _as_vectors(v: ArrayLike) -> FloatArray:
    """Return ``v`` as a float array of shape (3,) or (N, 3)."""
    arr = np.asarray(v, dtype=float)
    if arr.ndim not in (1, 2) or arr.shape[-1] != 3:
        raise ValueError(f"vectors need shape (3,) or (N, 3), got {arr.shape}")
    return arr


def ned_from_world(v: ArrayLike) -> FloatArray:
    """Convert world (ENU) vectors to NED: ``(y, x, -z)``.

    Args:
        v: World vectors (East, North, Up), shape (3,) or (N, 3); any unit
            (m, m/s, m/s², N, rad/s), returned in the same unit.

    Returns:
        The NED vectors (North, East, Down), same shape, a new array.
    """
    v = _as_vectors(v)
    if v.ndim == 1:  # one vector (every message): no stacking
        return np.array([v[1], v[0], -v[2]])
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def world_from_ned(v: ArrayLike) -> FloatArray:
    """Convert NED vectors to world (ENU): ``(y, x, -z)``.

    Args:
        v: NED vectors (North, East, Down), shape (3,) or (N, 3); any unit.

    Returns:
        The world vectors (East, North, Up), same shape and unit.
    """
    return ned_from_world(v)


def frd_from_flu(v: ArrayLike) -> FloatArray:
    """Convert body FLU vectors to body FRD: ``(x, -y, -z)``.

    Args:
        v: Body vectors (forward, left, up), shape (3,) or (N, 3); any unit,
            including body rates in rad/s.

    Returns:
        The body vectors (forward, right, down), same shape and unit.
    """
    v = _as_vectors(v)
    return v * np.array([1.0, -1.0, -1.0])


def flu_from_frd(v: ArrayLike) -> FloatArray:
    """Convert body FRD vectors to body FLU: ``(x, -y, -z)``.

    Args:
        v: Body vectors (forward, right, down), shape (3,) or (N, 3); any unit.

    Returns:
        The body vectors (forward, left, up), same shape and unit.
    """
    return frd_from_flu(v)


def q_ned_frd_from_q_world_flu(q: ArrayLike) -> FloatArray:
    """Convert a world/FLU attitude to the MAVLink NED/FRD attitude.

    ``Q_NED_FROM_WORLD ⊗ q ⊗ Q_FLU_FROM_FRD``: exact, linear in ``q`` and
    norm-preserving, so it neither normalizes nor flips signs.

    Args:
        q: ``q_world_flu`` ``[w, x, y, z]``, body FLU → world, shape (4,) or
            (..., 4).

    Returns:
        ``q_ned_frd``, body FRD → NED, same shape (MAVLink ``q``).
    """
    return q_multiply(q_multiply(Q_NED_FROM_WORLD, q), Q_FLU_FROM_FRD)


def q_world_flu_from_q_ned_frd(q: ArrayLike) -> FloatArray:
    """Convert a MAVLink NED/FRD attitude to the world/FLU attitude.

    ``Q_NED_FROM_WORLD* ⊗ q ⊗ Q_FLU_FROM_FRD*``, the exact inverse of
    `q_ned_frd_from_q_world_flu` (signs included).

    Args:
        q: ``q_ned_frd`` ``[w, x, y, z]``, body FRD → NED, shape (4,) or (..., 4).

    Returns:
        ``q_world_flu``, body FLU → world, same shape.
    """
    inner = q_multiply(q_conjugate(Q_NED_FROM_WORLD), q)
    return q_multiply(inner, q_conjugate(Q_FLU_FROM_FRD))


def yaw_ned_from_yaw_world(psi: float) -> float:
    """Convert a world yaw to a NED yaw: ``π/2 − psi``, wrapped.

    Args:
        psi: World yaw, rad, counter-clockwise from East seen from above.

    Returns:
        NED yaw, rad in (−π, π], clockwise from North seen from above.
    """
    return wrap_pi(math.pi / 2 - psi)


def yaw_world_from_yaw_ned(psi: float) -> float:
    """Convert a NED yaw to a world yaw: ``π/2 − psi``, wrapped.

    Args:
        psi: NED yaw, rad, clockwise from North seen from above.

    Returns:
        World yaw, rad in (−π, π], counter-clockwise from East seen from above.
    """
    return wrap_pi(math.pi / 2 - psi)
