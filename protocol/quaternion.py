"""Unit quaternions as numpy arrays, Hamilton convention, scalar first.

A quaternion is an array ``[w, x, y, z]`` (MAVLink's order; scipy and ROS use
``[x, y, z, w]``). Products are Hamilton products, ``i j = k``. A unit
quaternion ``q`` acts on vectors as the active rotation ``v' = q v q*``, so a
quaternion "of frame B in frame A" maps B coordinates of a vector to its A
coordinates, and composes as ``q_ac = q_ab ⊗ q_bc``.

The algebraic functions broadcast over leading axes: quaternions may be
``(4,)`` or ``(..., 4)``, vectors ``(3,)`` or ``(..., 3)`` and rotation
matrices ``(3, 3)`` or ``(..., 3, 3)``. The Euler-angle functions and
`q_angle_between` take single quaternions and return floats.

Euler angles are ZYX (aerospace): the rotation is ``Rz(yaw) Ry(pitch)
Rx(roll)``, i.e. intrinsic yaw, then pitch, then roll, all in radians and
right-handed about the axes of whichever frame pair the quaternion relates.

Rotations (`q_rotate`, the matrix conversions, `q_angle_between`) are
computed by ``scipy.spatial.transform.Rotation`` (``scalar_first=True``).
Hand-written on purpose: the algebra (`q_multiply`, `q_conjugate`,
`q_normalize`), which also takes quaternions that are not rotations and
runs in every frame conversion of every telemetry message; and the Euler
conversions, which run at every guidance tick and every SITL setpoint
(a scipy ``Rotation`` costs 10-20 µs to build, `q_from_euler_zyx` 1 µs)
and keep their own gimbal-lock rule. `wrap_pi` is the project's one angle
wrap (``protocol.frames`` re-exports it).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

FloatArray = NDArray[np.float64]

_GIMBAL_LOCK_COS = 1e-9
"""Below this cos(pitch), roll and yaw are not separable; roll is set to 0."""


def _as_quaternion(q: ArrayLike) -> FloatArray:
    """Return ``q`` as a float array whose last axis has length 4."""
    arr = np.asarray(q, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 4:
        raise ValueError(f"a quaternion needs shape (..., 4), got {arr.shape}")
    return arr


def _as_vector(v: ArrayLike) -> FloatArray:
    """Return ``v`` as a float array whose last axis has length 3."""
    arr = np.asarray(v, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"a vector needs shape (..., 3), got {arr.shape}")
    return arr


def q_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a ⊗ b``.

    Args:
        a: Left quaternion ``[w, x, y, z]``, shape (4,) or (..., 4).
        b: Right quaternion, broadcastable against ``a``.

    Returns:
        The product; as a rotation, ``b`` is applied first, then ``a``.
    """
    a, b = _as_quaternion(a), _as_quaternion(b)
    if a.ndim == 1 and b.ndim == 1:  # one product (every message): floats, same sums
        aw, ax, ay, az = a.tolist()
        bw, bx, by, bz = b.tolist()
        return np.array(
            [
                aw * bw - ax * bx - ay * by - az * bz,
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
            ]
        )
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def q_conjugate(q: ArrayLike) -> FloatArray:
    """Conjugate ``[w, -x, -y, -z]``: the inverse rotation of a unit quaternion.

    Args:
        q: Quaternion ``[w, x, y, z]``, shape (4,) or (..., 4).

    Returns:
        The conjugate, same shape.
    """
    return _as_quaternion(q) * np.array([1.0, -1.0, -1.0, -1.0])


def q_normalize(q: ArrayLike) -> FloatArray:
    """Scale ``q`` to unit norm.

    Args:
        q: Quaternion ``[w, x, y, z]``, shape (4,) or (..., 4).

    Returns:
        ``q / |q|``, same shape.

    Raises:
        ValueError: If a norm is zero or not finite; the message names the value.
    """
    q = _as_quaternion(q)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = ~np.isfinite(norm) | (norm == 0.0)
    if np.any(bad):
        value = q[np.broadcast_to(bad, q.shape)].reshape(-1, 4)[0]
        raise ValueError(f"cannot normalize the quaternion {value.tolist()}")
    return q / norm


def _rotations(q: FloatArray) -> Rotation:
    """Rotations (scipy) of unit quaternions ``(..., 4)``, leading axes flattened.

    The quaternions are copied: scipy needs writable buffers, and ``q`` may be
    a read-only view (a broadcast, a caller's constant).
    """
    return Rotation.from_quat(np.array(q.reshape(-1, 4)), scalar_first=True)


def q_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate the vector ``v`` by ``q``: the vector part of ``q v q*``.

    ``q`` is normalized first, so only its direction matters.

    Args:
        q: Quaternion ``[w, x, y, z]``, shape (4,) or (..., 4).
        v: Vector, shape (3,) or (..., 3), broadcastable against ``q``; any
            unit, returned in the same unit.

    Returns:
        The rotated vector; with ``q`` the attitude of frame B in frame A and
        ``v`` in B coordinates, it is ``v`` in A coordinates.
    """
    q, v = q_normalize(q), _as_vector(v)
    shape = np.broadcast_shapes(q.shape[:-1], v.shape[:-1])
    vs = np.array(np.broadcast_to(v, (*shape, 3)).reshape(-1, 3))  # writable
    rotated = _rotations(np.broadcast_to(q, (*shape, 4))).apply(vs)
    return rotated.reshape(*shape, 3)


def rotation_matrix_from_q(q: ArrayLike) -> FloatArray:
    """Rotation matrix of ``q``, with ``R @ v == q_rotate(q, v)``.

    Args:
        q: Quaternion ``[w, x, y, z]``, shape (4,) or (..., 4); normalized first.

    Returns:
        The proper orthogonal matrix, shape (3, 3) or (..., 3, 3).
    """
    q = q_normalize(q)
    return _rotations(q).as_matrix().reshape(*q.shape[:-1], 3, 3)


def q_from_rotation_matrix(r: ArrayLike, atol: float = 1e-6) -> FloatArray:
    """Unit quaternion of a rotation matrix, with ``w >= 0``.

    Args:
        r: Proper orthogonal matrix, shape (3, 3) or (..., 3, 3).
        atol: Largest accepted entry of ``R^T R - I`` and of ``det R - 1``.

    Returns:
        ``q`` with ``rotation_matrix_from_q(q) == r``, shape (4,) or (..., 4);
        of the two quaternions of a rotation, the one with ``w >= 0``.

    Raises:
        ValueError: If ``r`` has the wrong shape, is not finite or is not a
            rotation within ``atol``.
    """
    r = np.asarray(r, dtype=float)
    if r.ndim < 2 or r.shape[-2:] != (3, 3):
        raise ValueError(f"a rotation matrix needs shape (..., 3, 3), got {r.shape}")
    gram = np.swapaxes(r, -1, -2) @ r
    if not np.all(np.isfinite(r)) or (
        np.max(np.abs(gram - np.eye(3)), initial=0.0) > atol
        or np.max(np.abs(np.linalg.det(r) - 1.0), initial=0.0) > atol
    ):
        raise ValueError(f"not a rotation matrix within {atol}: {r.tolist()}")
    q = Rotation.from_matrix(r.reshape(-1, 3, 3)).as_quat(scalar_first=True)
    q = q.reshape(*r.shape[:-2], 4)
    return np.where(q[..., :1] < 0.0, -q, q)


def q_from_euler_zyx(roll: float, pitch: float, yaw: float) -> FloatArray:
    """Quaternion of ZYX Euler angles: ``Rz(yaw) Ry(pitch) Rx(roll)``.

    With half angles, ``w = cφcθcψ + sφsθsψ``, ``x = sφcθcψ − cφsθsψ``,
    ``y = cφsθcψ + sφcθsψ``, ``z = cφcθsψ − sφsθcψ`` (mavlink.md §1).

    Args:
        roll: φ, rad, about the body x axis.
        pitch: θ, rad, about the intermediate y axis.
        yaw: ψ, rad, about the parent z axis.

    Returns:
        The unit quaternion ``[w, x, y, z]``, shape (4,).
    """
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def wrap_pi(angle: float) -> float:
    """Wrap an angle to (−π, π].

    Args:
        angle: Angle in rad.

    Returns:
        The equivalent angle in (−π, π], rad; NaN stays NaN.
    """
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def euler_zyx_from_q(q: ArrayLike) -> tuple[float, float, float]:
    """ZYX Euler angles of ``q``, the inverse of `q_from_euler_zyx`.

    Pitch is ``atan2(−R20, hypot(R21, R22))``, accurate up to ±π/2 and never
    out of domain (no ``asin`` of a value rounded past 1). Roll and yaw come
    from the two combinations the quaternion determines directly,
    ``yaw + roll = 2 atan2(z + x, w − y)`` and
    ``yaw − roll = 2 atan2(z − x, w + y)`` (their common factors,
    ``cos(θ/2) ∓ sin(θ/2)``, are never negative for θ in [−π/2, π/2]), so
    near gimbal lock the error goes into the combination that no longer
    matters. At gimbal lock (``cos(pitch) < 1e-9``) only ``yaw − roll``
    (pitch +π/2) or ``yaw + roll`` (pitch −π/2) is defined: roll is reported
    as 0 and yaw carries that angle.

    Args:
        q: Quaternion ``[w, x, y, z]``, shape (4,); normalized first.

    Returns:
        ``(roll, pitch, yaw)`` in rad; roll and yaw in (−π, π], pitch in
        [−π/2, π/2].

    Raises:
        ValueError: If ``q`` is not one quaternion or cannot be normalized.
    """
    q = q_normalize(q)
    if q.shape != (4,):
        raise ValueError(f"euler_zyx_from_q takes one quaternion, got {q.shape}")
    w, x, y, z = (float(c) for c in q)
    cos_pitch = math.hypot(2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    pitch = math.atan2(-2 * (x * z - w * y), cos_pitch)
    yaw_plus_roll = 2 * math.atan2(z + x, w - y)
    yaw_minus_roll = 2 * math.atan2(z - x, w + y)
    if cos_pitch < _GIMBAL_LOCK_COS:
        return 0.0, pitch, wrap_pi(yaw_minus_roll if pitch > 0 else yaw_plus_roll)
    roll = wrap_pi((yaw_plus_roll - yaw_minus_roll) / 2)
    yaw = wrap_pi((yaw_plus_roll + yaw_minus_roll) / 2)
    return roll, pitch, yaw


def q_angle_between(a: ArrayLike, b: ArrayLike) -> float:
    """Angle of the rotation that takes attitude ``a`` to attitude ``b``.

    Sign-invariant: ``q`` and ``-q`` are the same attitude.

    Args:
        a: Quaternion ``[w, x, y, z]``, shape (4,); normalized first.
        b: Quaternion, shape (4,); normalized first.

    Returns:
        The angle in rad, in [0, π].

    Raises:
        ValueError: If ``a`` or ``b`` is not one quaternion or cannot be
            normalized.
    """
    a, b = q_normalize(a), q_normalize(b)
    if a.shape != (4,) or b.shape != (4,):
        raise ValueError(f"q_angle_between takes two (4,) arrays, got {a.shape}")
    ra, rb = _rotations(a), _rotations(b)
    return float((ra.inv() * rb).magnitude()[0])
