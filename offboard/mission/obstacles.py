"""Keep-out obstacles: axis-aligned boxes and vertical cylinders.

World frame (x, y horizontal, z up), metres. Each shape gives its exact
signed distance (negative inside), a unit outward normal (a subgradient
of the signed distance, which is convex because the shapes are convex)
and its support function ``h(n) = max over the shape of n . x``. The
planner keeps a point ``r`` out of a shape with the half-space
``n . r >= h(n) + margin`` for a unit ``n`` of its choice: every such
half-space lies outside the shape, so the constraint is conservative for
any ``n`` (`offboard.planning.nonconvex.keepout`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _frozen(values: object, shape: tuple[int, ...]) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ValueError(f"expected {shape} finite numbers, got {values!r}")
    array.setflags(write=False)
    return array


def _unit_rows(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Rows of ``v`` normalised; rows of (near) zero length become ``fallback``."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    safe = np.where(norm > 1e-12, norm, 1.0)
    return np.where(norm > 1e-12, v / safe, fallback)


@dataclass(frozen=True, eq=False)
class Box:
    """The axis-aligned box ``lo_world <= x <= hi_world`` (m, world frame)."""

    lo_world: np.ndarray
    hi_world: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo_world", _frozen(self.lo_world, (3,)))
        object.__setattr__(self, "hi_world", _frozen(self.hi_world, (3,)))
        if not np.all(self.lo_world < self.hi_world):
            raise ValueError(
                f"box lo {self.lo_world.tolist()} must be < hi "
                f"{self.hi_world.tolist()} in every component"
            )

    @property
    def center_world(self) -> np.ndarray:
        """Centre of the box, m."""
        return (self.lo_world + self.hi_world) / 2

    def _excess(self, points_world: np.ndarray) -> np.ndarray:
        half = (self.hi_world - self.lo_world) / 2
        return np.abs(np.asarray(points_world, float) - self.center_world) - half

    def signed_distance(self, points_world: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance to the box (m), negative inside, shape (...)."""
        d = self._excess(points_world)
        outside = np.linalg.norm(np.maximum(d, 0.0), axis=-1)
        return outside + np.minimum(np.max(d, axis=-1), 0.0)

    def normal(self, points_world: np.ndarray) -> np.ndarray:
        """Unit outward normal of the nearest boundary point, (..., 3).

        Outside: from the nearest point of the box to the point. Inside:
        the normal of the nearest face (the first axis on ties).
        """
        p = np.asarray(points_world, float)
        offset = p - self.center_world
        sign = np.where(offset >= 0, 1.0, -1.0)
        d = self._excess(p)
        outside = np.maximum(d, 0.0) * sign
        face = np.zeros_like(d)
        np.put_along_axis(face, np.argmax(d, axis=-1)[..., None], 1.0, axis=-1)
        inside = face * sign
        is_out = (np.max(d, axis=-1) > 0)[..., None]
        return _unit_rows(np.where(is_out, outside, inside), inside)

    def support(self, normals: np.ndarray) -> np.ndarray:
        """``max_{x in box} n . x`` for each row n of ``normals``, m."""
        n = np.asarray(normals, float)
        half = (self.hi_world - self.lo_world) / 2
        return n @ self.center_world + np.abs(n) @ half


@dataclass(frozen=True, eq=False)
class Cylinder:
    """A vertical cylinder: ``|xy - center| <= radius`` and ``z_lo <= z <= z_hi``.

    Attributes:
        center_xy_world: axis position (x, y), m.
        radius_m: radius, m (> 0).
        z_lo_m, z_hi_m: bottom and top, m (z_lo < z_hi).
    """

    center_xy_world: np.ndarray
    radius_m: float
    z_lo_m: float
    z_hi_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_xy_world", _frozen(self.center_xy_world, (2,)))
        if not self.radius_m > 0:
            raise ValueError(f"cylinder radius {self.radius_m} must be > 0 m")
        if not self.z_lo_m < self.z_hi_m:
            raise ValueError(f"cylinder z {self.z_lo_m} must be < {self.z_hi_m}")

    def _parts(self, points_world: np.ndarray) -> tuple[np.ndarray, ...]:
        p = np.asarray(points_world, float)
        rel_xy = p[..., :2] - self.center_xy_world
        radial = np.linalg.norm(rel_xy, axis=-1)
        mid, half = (self.z_lo_m + self.z_hi_m) / 2, (self.z_hi_m - self.z_lo_m) / 2
        dz = p[..., 2] - mid
        return rel_xy, radial - self.radius_m, np.abs(dz) - half, dz

    def signed_distance(self, points_world: np.ndarray) -> np.ndarray:
        """Exact Euclidean distance to the cylinder (m), negative inside, (...)."""
        _, d_r, d_z, _ = self._parts(points_world)
        outside = np.hypot(np.maximum(d_r, 0.0), np.maximum(d_z, 0.0))
        return outside + np.minimum(np.maximum(d_r, d_z), 0.0)

    def normal(self, points_world: np.ndarray) -> np.ndarray:
        """Unit outward normal of the nearest boundary point, (..., 3).

        The radial direction is +x on the axis itself (a deterministic
        choice; the planner's nudges keep paths off that case).
        """
        rel_xy, d_r, d_z, dz = self._parts(points_world)
        e_r = _unit_rows(rel_xy, np.array([1.0, 0.0]))
        s_z = np.where(dz >= 0, 1.0, -1.0)
        zeros = np.zeros_like(d_r)
        radial = np.concatenate([e_r, zeros[..., None]], axis=-1)
        vertical = np.stack([zeros, zeros, s_z], axis=-1)
        outside = np.concatenate(
            [
                e_r * np.maximum(d_r, 0.0)[..., None],
                (s_z * np.maximum(d_z, 0.0))[..., None],
            ],
            axis=-1,
        )
        inside = np.where((d_r >= d_z)[..., None], radial, vertical)
        is_out = (np.maximum(d_r, d_z) > 0)[..., None]
        return _unit_rows(np.where(is_out, outside, inside), inside)

    def support(self, normals: np.ndarray) -> np.ndarray:
        """``max_{x in cylinder} n . x`` for each row n of ``normals``, m."""
        n = np.asarray(normals, float)
        n_xy = n[..., :2]
        z_part = np.maximum(n[..., 2] * self.z_lo_m, n[..., 2] * self.z_hi_m)
        return (
            n_xy @ self.center_xy_world
            + self.radius_m * np.linalg.norm(n_xy, axis=-1)
            + z_part
        )


Obstacle = Box | Cylinder
"""Any keep-out shape."""


def describe(obstacle: Obstacle) -> str:
    """A short human description, for messages."""
    if isinstance(obstacle, Box):
        return f"box {obstacle.lo_world.tolist()} .. {obstacle.hi_world.tolist()}"
    return (
        f"cylinder at {obstacle.center_xy_world.tolist()} radius "
        f"{obstacle.radius_m} z {obstacle.z_lo_m} .. {obstacle.z_hi_m}"
    )
