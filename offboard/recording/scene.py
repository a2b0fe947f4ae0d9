"""The static scene of a flight recording: room, corridors, obstacles, waypoints.

World frame (x East, y North, z up), m. The room's free (infinite) bounds
are replaced by the mission's extent plus 1 m, so that it can be drawn.
The room is context (a dim wireframe, no label); corridors are translucent
blue, obstacles translucent vermillion; only the waypoints are labelled,
with their time on the vehicle clock once the flight plan is known (the
time axis of every plot) and on the ``mission_time`` timeline (the mission
file's clock).
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from offboard.mission.model import Mission
from offboard.mission.obstacles import Box, Cylinder
from offboard.recording.paths import (
    AXES,
    BLUE,
    GREEN,
    GREY,
    MISSION_TIMELINE,
    VERMILLION,
    FloatArray,
)

WAYPOINT_RADIUS_UI = -6.0
"""Waypoint marker radius, ui points (negative: screen size, any framing)."""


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


def waypoint_points(
    mission: Mission, room: tuple, mission_start_s: float | None = None
) -> tuple[FloatArray, list[str]]:
    """Waypoint positions as drawn, and their labels.

    Args:
        mission: the mission (world frame, m).
        room: (lower, upper) corners of the drawn room (`scene_box`), m.
        mission_start_s: vehicle time of the mission segment's start, s;
            the labels then give the vehicle time and the mission time
            (``t = 9.31 s (mission_time 2 s)``), else only the latter.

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
        when = f"{MISSION_TIMELINE} {w.time:g} s"
        if mission_start_s is not None:
            when = f"t = {mission_start_s + w.time:.2f} s ({when})"
        labels.append(f"{name}, {when}" + (f" ({free_axes} free)" if free_axes else ""))
    return np.array(positions, dtype=float).reshape(-1, 3), labels


def obstacle_shapes(mission: Mission, room: tuple) -> tuple[list, list]:
    """The mission's obstacles as drawn, clipped to the room.

    Returns:
        (boxes as (lower, upper) corner pairs, cylinders as (centre (3,),
        radius, length)), world m.
    """
    boxes_, cylinders = [], []
    for o in mission.obstacles:
        if isinstance(o, Box):
            boxes_.append((np.clip(o.lo_world, *room), np.clip(o.hi_world, *room)))
        elif isinstance(o, Cylinder):
            z_lo = max(o.z_lo_m, float(room[0][2]))
            z_hi = min(o.z_hi_m, float(room[1][2]))
            centre = np.array([*o.center_xy_world, (z_lo + z_hi) / 2])
            cylinders.append((centre, o.radius_m, z_hi - z_lo))
    return boxes_, cylinders


def log_scene(rec: rr.RecordingStream, mission: Mission) -> tuple:
    """Log the room, corridors, obstacles and waypoints (static).

    Returns:
        The drawn room's (lower, upper) corners, m (`scene_box`).
    """
    room = scene_box(mission)
    centre, half = boxes(*room)
    rec.log(
        "/world/room",
        rr.Boxes3D(
            centers=[centre],
            half_sizes=[half],
            colors=[(*GREY, 110)],
            fill_mode="MajorWireframe",
        ),
        static=True,
    )
    if mission.corridors:
        lower = np.array([np.clip(c.lower, *room) for c in mission.corridors])
        upper = np.array([np.clip(c.upper, *room) for c in mission.corridors])
        centres, halves = boxes(lower, upper)
        rec.log(
            "/world/corridors",
            rr.Boxes3D(
                centers=centres,
                half_sizes=halves,
                colors=[(*BLUE, 40)],
                fill_mode="TransparentFillMajorWireframe",
            ),
            static=True,
        )
    box_list, cylinders = obstacle_shapes(mission, room)
    if box_list:
        centres, halves = boxes(
            np.array([b[0] for b in box_list]), np.array([b[1] for b in box_list])
        )
        rec.log(
            "/world/obstacles",
            rr.Boxes3D(
                centers=centres,
                half_sizes=halves,
                colors=[(*VERMILLION, 90)],
                fill_mode="TransparentFillMajorWireframe",
            ),
            static=True,
        )
    if cylinders:
        rec.log(
            "/world/obstacles",
            rr.Cylinders3D(
                centers=[c[0] for c in cylinders],
                radii=[c[1] for c in cylinders],
                lengths=[c[2] for c in cylinders],
                colors=[(*VERMILLION, 90)],
                fill_mode="TransparentFillMajorWireframe",
            ),
            static=True,
        )
    log_waypoints(rec, mission, room)
    return room


def log_waypoints(
    rec: rr.RecordingStream,
    mission: Mission,
    room: tuple,
    mission_start_s: float | None = None,
) -> None:
    """Log (or log again, with vehicle times) the labelled waypoints (static)."""
    points, labels = waypoint_points(mission, room, mission_start_s)
    if len(points):
        rec.log(
            "/world/waypoints",
            rr.Points3D(
                points, radii=WAYPOINT_RADIUS_UI, colors=[GREEN], labels=labels
            ),
            static=True,
        )
