"""The static scene of a flight recording: the room, corridors and waypoints.

World frame (x East, y North, z up), m. The room's free (infinite) bounds
are replaced by the mission's extent plus 1 m, so that it can be drawn.
"""

from __future__ import annotations

import numpy as np

from offboard.mission.model import Mission
from offboard.recording.paths import AXES, FloatArray


def scene_box(mission: Mission) -> tuple[FloatArray, FloatArray]:
    """The room as drawn: free (infinite) bounds replaced by the mission's extent.

    Args:
        mission: the mission (world frame, m).

    Returns:
        (lower, upper) corners (3,), world m; a free bound is the extreme
        of the start, final, waypoint and corridor positions, plus 1 m.
    """
    points = [mission.start_position, mission.final_position]
    for w in mission.waypoints:
        points.append(
            np.where(np.isnan(w.position), mission.start_position, w.position)
        )
    for c in mission.corridors:
        points += [c.lower, c.upper]
    stacked = np.array(points, dtype=float)
    stacked = np.where(np.isfinite(stacked), stacked, np.nan)
    lo = np.nanmin(stacked, axis=0) - 1.0
    hi = np.nanmax(stacked, axis=0) + 1.0
    lower = np.where(np.isfinite(mission.room_lower), mission.room_lower, lo)
    upper = np.where(np.isfinite(mission.room_upper), mission.room_upper, hi)
    return lower, upper


def boxes(lower: FloatArray, upper: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centres and half sizes of boxes given by their corners.

    Args:
        lower: lower corners (..., 3), m.
        upper: upper corners (..., 3), m.

    Returns:
        (centres, half sizes), each (..., 3), m.
    """
    return (lower + upper) / 2, (upper - lower) / 2


def waypoint_points(mission: Mission, room: tuple) -> tuple[FloatArray, list[str]]:
    """Waypoint positions as drawn, and their labels.

    Args:
        mission: the mission (world frame, m).
        room: (lower, upper) corners of the drawn room (`scene_box`), m.

    Returns:
        (w, 3) positions, world m (a free component at the room's centre),
        and one label per waypoint (name, time, free axes).
    """
    centre = (room[0] + room[1]) / 2
    positions, labels = [], []
    for i, w in enumerate(mission.waypoints):
        free = np.isnan(w.position)
        positions.append(np.where(free, centre, w.position))
        name = w.name or f"waypoint {i}"
        free_axes = "".join(a for a, f in zip(AXES, free, strict=True) if f)
        labels.append(
            f"{name} @ {w.time:g} s" + (f" ({free_axes} free)" if free_axes else "")
        )
    return np.array(positions, dtype=float).reshape(-1, 3), labels
