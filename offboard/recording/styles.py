"""Static styles of a flight recording: series names, colours, widths; the airframe.

Logged once per recording (the plan's once per plan), as ``SeriesLines``
on the series entities of `offboard.recording.paths`. Planned is a wide
translucent blue band, flown a thin orange line over it (Okabe & Ito's
colour-blind-safe pair), the vehicle's own a purple hairline on top.
The airframe is drawn in the body frame (FLU), m.
"""

from __future__ import annotations

import numpy as np
import rerun as rr

from offboard.recording.paths import (
    AXES,
    AXIS_COLORS,
    FLOWN,
    GREY,
    PLANNED_RGBA,
    SKY_BLUE,
    planned_series,
    sigma_series,
)
from offboard.recording.ticks import PLANNED_WIDTH, flown_styles

VEHICLE_HALF_SIZE = (0.046, 0.046, 0.012)
"""Half sizes of the drawn airframe's bounding box, m (a Crazyflie: 92 mm
motor to motor)."""
VEHICLE_DRAW_SCALE = 3.0
"""The airframe is drawn this many times its size, so that it reads at the
scale of a room (its position and attitude are exact)."""
ARM_RADIUS_UI = -2.5
"""Line radius of the drawn arms, ui points."""


def log_flown_styles(rec: rr.RecordingStream) -> None:
    """Names, colours and widths of the flown series, and the reference's."""
    for entity, name, color, width in flown_styles():
        rec.log(
            entity,
            rr.SeriesLines(names=[name], colors=[color], widths=[width]),
            static=True,
        )
    for q in ("position", "velocity"):
        rec.log(
            f"/flight/reference/{q}",
            rr.SeriesLines(
                names=list(AXES), colors=list(AXIS_COLORS), widths=[1.5] * 3
            ),
            static=True,
        )


def log_plan_styles(rec: rr.RecordingStream, index: int) -> None:
    """Names and colours of the ``index``-th plan's series (later: replans)."""
    tag = "planned" if index == 0 else f"replanned {index}"
    color = PLANNED_RGBA if index == 0 else (*SKY_BLUE, 170)
    style = rr.SeriesLines(names=[tag], colors=[color], widths=[PLANNED_WIDTH])
    for q in ("position", "velocity", "u"):
        for a in AXES:
            rec.log(planned_series(q, a, index), style, static=True)
    rec.log(
        sigma_series(index),
        rr.SeriesLines(names=[f"sigma {tag}"], colors=[color], widths=[PLANNED_WIDTH]),
        static=True,
    )


def airframe_arms() -> np.ndarray:
    """The two diagonals motor to motor (2, 2, 3), body FLU, m (drawn scale)."""
    h = VEHICLE_DRAW_SCALE * np.array(VEHICLE_HALF_SIZE)
    return np.array(
        [
            [[-h[0], -h[1], 0.0], [h[0], h[1], 0.0]],
            [[-h[0], h[1], 0.0], [h[0], -h[1], 0.0]],
        ]
    )


def log_airframe(rec: rr.RecordingStream) -> None:
    """The vehicle's body axes, box and arms under ``/world/vehicle`` (static)."""
    scale = VEHICLE_DRAW_SCALE
    rec.log("/world/vehicle", rr.TransformAxes3D(0.1 * scale), static=True)
    rec.log(
        "/world/vehicle/body",
        rr.Boxes3D(
            half_sizes=[scale * np.array(VEHICLE_HALF_SIZE)],
            colors=[(*FLOWN, 200)],
            fill_mode="Solid",
        ),
        static=True,
    )
    rec.log(
        "/world/vehicle/arms",
        rr.LineStrips3D(airframe_arms(), colors=[GREY], radii=ARM_RADIUS_UI),
        static=True,
    )
