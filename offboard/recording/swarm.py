"""A swarm flight's recording: every vehicle under ``/vehicles/<name>``.

World frame (x East, y North, z up), m; one ``time`` timeline in seconds
from the swarm's mission start (the common clock), stamped with `time_ns`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from offboard.recording.paths import (
    BLUE,
    GREEN,
    GREY,
    ORANGE,
    PURPLE,
    RED,
    FloatArray,
    time_column,
    time_ns,
    to_json,
)
from offboard.recording.scene import boxes

SWARM_COLORS = (BLUE, RED, GREEN, ORANGE, PURPLE, (0, 170, 170), (200, 120, 60), GREY)
"""One colour per vehicle, in the swarm file's order (repeating)."""


def swarm_vehicle_path(name: str, part: str) -> str:
    """Entity path of one vehicle's ``part`` in a swarm recording."""
    return f"/vehicles/{name}/{part}"


def record_swarm(
    path: str | Path,
    paths: Any,
    room: tuple[FloatArray, FloatArray],
    required_separation_m: float,
    summary: Mapping[str, object],
    application_id: str = "lcvx-offboard-swarm",
) -> Path:
    """Write a swarm flight's recording: every vehicle under ``/vehicles/<name>``.

    Entities: ``/world/room`` (Boxes3D); per vehicle
    ``/vehicles/<name>/plan`` and ``/vehicles/<name>/flown`` (LineStrips3D,
    static) and ``/vehicles/<name>/position`` (Points3D on the ``time``
    timeline); ``/series/separation/flown`` and ``/series/separation/required``
    (Scalars, m); ``/metadata/outcome`` (TextDocument, the JSON summary).
    Time is seconds from the swarm's mission start (the common clock).

    Args:
        path: the ``.rrd`` to write (overwritten).
        paths: an `offboard.swarm.separation.SwarmPaths`.
        room: lower and upper corner of the room, world m.
        required_separation_m: the swarm's minimum separation, m.
        summary: the swarm summary (JSON-ready).
        application_id: the recording's application id.

    Returns:
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application_id)
    rec.set_sinks(rr.FileSink(str(path)))
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    lower, upper = (np.asarray(c, float) for c in room)
    centers, half = boxes(lower, upper)
    rec.log("/world/room", rr.Boxes3D(centers=[centers], half_sizes=[half],
                                      colors=[GREY]), static=True)  # fmt: skip
    for k, name in enumerate(paths.names):
        color = SWARM_COLORS[k % len(SWARM_COLORS)]
        _, planned = paths.planned[name]
        t, flown = paths.flown[name]
        rec.log(swarm_vehicle_path(name, "plan"),
                rr.LineStrips3D([planned], colors=[color], radii=0.005,
                                labels=[f"{name} planned"]), static=True)  # fmt: skip
        rec.log(swarm_vehicle_path(name, "flown"),
                rr.LineStrips3D([flown], colors=[color], radii=0.01,
                                labels=[f"{name} flown"]), static=True)  # fmt: skip
        if len(t):
            rec.send_columns(
                swarm_vehicle_path(name, "position"),
                indexes=[time_column(time_ns(t))],
                columns=rr.Points3D.columns(
                    positions=flown, radii=np.full(len(t), 0.046),
                    colors=np.tile(color, (len(t), 1)),
                ),
            )  # fmt: skip
    t, dmin = paths.separation
    if len(t):
        rec.send_columns("/series/separation/flown", indexes=[time_column(time_ns(t))],
                         columns=rr.Scalars.columns(scalars=dmin))  # fmt: skip
        ends = time_ns(np.array([t[0], t[-1]]))
        rec.send_columns("/series/separation/required", indexes=[time_column(ends)],
                         columns=rr.Scalars.columns(
                             scalars=np.full(2, required_separation_m)))  # fmt: skip
    rec.log("/metadata/outcome", rr.TextDocument(to_json(summary)), static=True)
    rec.flush()
    rec.disconnect()
    return path
