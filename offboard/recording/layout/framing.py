"""Where the 3D view's camera sits: the flown path filling the view.

`fit_camera` looks at a set of points (the flown path, world m) from each
of a fan of directions on the south side (so x runs left to right, z up)
at a fixed elevation, puts the eye at the distance where the points'
perspective projection just fits `FILL` of the view (vertical field of
view `FIELD_OF_VIEW_RAD`, width `ASPECT` times the height), centred, and
keeps the direction whose projection covers the most of the view. A path
seen edge on (a diagonal flight looked at along its line) is so avoided.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from offboard.recording.paths import FloatArray

FIELD_OF_VIEW_RAD = np.radians(55.0)
"""The viewer's vertical field of view (rerun's default), rad."""
ASPECT = 1.5
"""Width over height assumed for the 3D view (the default layout gives it
60 % of the window's width and 75 % of its height: 1.5 to 2 on screens)."""
FILL = 0.8
"""Share of the view, in its tighter direction, that the points span."""
ELEVATION_RAD = np.radians(35.0)
"""The eye's height above the horizontal, seen from the target, rad."""
AZIMUTHS_RAD = np.radians(np.arange(-165.0, -14.0, 7.5))
"""Candidate directions of the eye from the target (0 = east, -90 = south)."""
MIN_FRAMED_M = 0.6
"""Smallest framed extent, m (a hover still shows the vehicle in context)."""
_ITERATIONS = 6
"""Re-centring passes (each moves the target to the projection's centre)."""


@dataclass(frozen=True)
class Camera:
    """An orbital eye (world m) and how much of the view the points fill.

    Attributes:
        position: the eye (3,), world m.
        target: the look target (3,), world m (the eye turns around it).
        fill: the points' projected width and height over the view's (0..1).
    """

    position: FloatArray
    target: FloatArray
    fill: tuple[float, float]


def _basis(direction: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Right, up and forward unit vectors of an eye at ``direction`` from its target."""
    forward = -direction / np.linalg.norm(direction)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward), forward


def _fit_along(points: FloatArray, direction: FloatArray) -> Camera:
    """The camera on ``direction`` (world, from the target) fitting ``points``."""
    right, up, forward = _basis(direction)
    ty = FILL * np.tan(FIELD_OF_VIEW_RAD / 2)
    tx = ASPECT * ty
    target = (points.min(axis=0) + points.max(axis=0)) / 2
    floor = MIN_FRAMED_M / 2 / ty

    def fitted(target: FloatArray) -> tuple[float, FloatArray, FloatArray]:
        """The distance that fits the points about ``target``; their tangents."""
        rel = points - target
        a, b, z = rel @ right, rel @ up, rel @ forward
        need = np.maximum(np.abs(a) / tx, np.abs(b) / ty) - z
        distance = max(float(need.max()), floor)
        return distance, a / (distance + z), b / (distance + z)

    for _ in range(_ITERATIONS):
        distance, x, y = fitted(target)
        shift = (x.max() + x.min()) / 2 * right + (y.max() + y.min()) / 2 * up
        target = target + distance * shift
    distance, x, y = fitted(target)
    fill = (float(np.ptp(x)) / (2 * tx / FILL), float(np.ptp(y)) / (2 * ty / FILL))
    return Camera(target - distance * forward, target, fill)


def fit_camera(points: FloatArray) -> Camera:
    """The camera that shows ``points`` (n, 3), world m, largest.

    Returns:
        The `Camera` of the candidate direction (`AZIMUTHS_RAD`, at
        `ELEVATION_RAD`) whose fitted projection covers the largest share
        of the view; the southmost of equals.

    Raises:
        ValueError: no finite point.
    """
    points = np.asarray(points, float).reshape(-1, 3)
    points = points[np.all(np.isfinite(points), axis=1)]
    if not len(points):
        raise ValueError("fit_camera: no finite point to frame")
    order = np.argsort(np.abs(AZIMUTHS_RAD + np.pi / 2), kind="stable")
    best: Camera | None = None
    for azimuth in AZIMUTHS_RAD[order]:
        direction = np.array(
            [
                np.cos(ELEVATION_RAD) * np.cos(azimuth),
                np.cos(ELEVATION_RAD) * np.sin(azimuth),
                np.sin(ELEVATION_RAD),
            ]
        )
        camera = _fit_along(points, direction)
        if best is None or np.prod(camera.fill) > np.prod(best.fill) + 1e-9:
            best = camera
    assert best is not None
    return best


def box_corners(lower: FloatArray, upper: FloatArray) -> FloatArray:
    """The 8 corners (8, 3) of the box from ``lower`` to ``upper``, m."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    pick = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    return np.where(pick == 0, lower, upper)
