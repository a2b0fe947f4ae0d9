"""The recording's layout: timeline, stamps, entity paths, colours, documents.

`offboard.recording.writer.FlightRecorder` writes these entities and
`offboard.recording.reader.read_recording` reads them back; every stamp is
`time_ns` of a vehicle time and every JSON document is `to_json` of a value.

Frames and units: world frame (x East, y North, z up), SI units (m, m/s,
m/s^2, s); attitudes are drawn and plotted in world/FLU (ZYX Euler angles in
degrees, converted from MAVLink's NED/FRD with `protocol.frames`).

Time: one timeline, ``time`` (a duration), in vehicle seconds, stamped in
integer nanoseconds ``round(t * 1e9)`` (`time_ns`) on both the planned and
the flown side, so a tick logged at exactly a node's time has the node's
stamp. A planned node's time is ``(t0 + segment.start_t) + plan.t[k]``.

Entity paths (``{a}`` is one of x, y, z; ``{e}`` one of roll, pitch, yaw):

==================================  ===========================================
static
``/world``                          view coordinates, right-handed z up
``/world/room``                     Boxes3D: the room (free bounds clipped)
``/world/corridors``                Boxes3D: the corridors, clipped to the room
``/world/waypoints``                Points3D (a free component at room centre)
``/world/plan/path``                LineStrips3D: planned path, one per segment
``/world/vehicle/body``             Boxes3D: the airframe, in the body frame
``/metadata/mission``               TextDocument: the mission file's text
``/metadata/info``                  TextDocument: JSON (profile, planner, ...)
``/metadata/outcome``               TextDocument: JSON summary (at the end)
``/metadata/segments``              TextDocument: JSON segment names and times
``/metadata/summary``               TextDocument: Markdown, the rounded numbers
                                    (at the end; for the summary panel)
``/world/obstacles``                Boxes3D and Cylinders3D: keep-out shapes
``/flight/segment``                 StateChange: the segment flown from each
                                    segment's start (the segments lane)
planned (one ``send_columns`` per series, at the plan's nodes)
``/series/position/{a}/planned``    Scalars, m
``/series/velocity/{a}/planned``    Scalars, m/s
``/series/u/{a}/planned``           Scalars: ZOH u at each interval's start
``/series/thrust/sigma``            Scalars: the plan's thrust slack, m/s^2
flown (every tick; sent in batches, see below)
``/series/position/{a}/flown``      Scalars: the estimate, m
``/series/position/{a}/vehicle``    Scalars: the vehicle's own, m (optional)
``/series/velocity/{a}/flown``      Scalars: the estimate, m/s
``/series/velocity/{a}/vehicle``    Scalars: the vehicle's own (optional)
``/series/u/{a}/commanded``         Scalars: commanded specific force, m/s^2
``/series/error/{a}``               Scalars: reference - estimate, m
``/series/error/norm``              Scalars: the runner's error, m
``/series/thrust/commanded``        Scalars: ``|u|`` commanded, m/s^2
``/series/thrust_normalized/commanded``  Scalars: MAVLink thrust, 0..1
``/series/attitude/{e}/commanded``  Scalars: deg
``/series/attitude/{e}/measured``   Scalars: deg (optional)
``/flight/reference/position``      Scalars (3 wide): the reference, m
``/flight/reference/velocity``      Scalars (3 wide): the reference, m/s
``/world/vehicle``                  Transform3D: the vehicle's position (own,
                                    else the estimate) and attitude (measured,
                                    else commanded)
``/world/thrust``                   Arrows3D: u at the vehicle, THRUST_ARROW_M
``/world/reference``                Points3D: the reference position
``/world/flown/path``               LineStrips3D: one strip per batch (the
                                    blueprint shows all up to the cursor)
==================================  ===========================================

A plan logged again (a replanned landing) goes to the same entities with a
suffix ``_1``, ``_2``, ...: ``/world/plan/path_1``, ``.../planned_1``,
``/series/thrust/sigma_1``, ``/metadata/segments_1``; `read_recording` lets
each later plan replace the earlier ones from its first sample on.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import is_dataclass
from enum import Enum

import numpy as np
import rerun as rr

TIMELINE = "time"
"""The recording's one timeline: vehicle time, a duration in ns."""
AXES = ("x", "y", "z")
"""The world axes of the per-axis series (``{a}``)."""
EULER = ("roll", "pitch", "yaw")
"""The ZYX Euler angles of the attitude series (``{e}``)."""

# Okabe & Ito's colour-blind-safe palette, RGB 0..255 (shared by the flight
# and swarm files): planned is always blue, flown always orange.
BLUE = (0, 114, 178)
ORANGE = (230, 159, 0)
SKY_BLUE = (86, 180, 233)
GREEN = (0, 158, 115)
YELLOW = (240, 228, 66)
VERMILLION = (213, 94, 0)
PURPLE = (204, 121, 167)
GREY = (150, 150, 150)
PLANNED, FLOWN, VEHICLE, COMMANDED = BLUE, ORANGE, PURPLE, VERMILLION
"""Roles: the plan, the estimate flown, the vehicle's own, the commands."""
PLANNED_RGBA = (*BLUE, 150)
"""The plan drawn wide and translucent, so the thin flown line shows on it."""
AXIS_COLORS = (VERMILLION, GREEN, BLUE)
"""x, y, z of a per-axis series drawn together (the tracking error)."""

FloatArray = np.ndarray
"""A float numpy array (world frame, SI units unless said otherwise)."""


def time_ns(t: float | np.ndarray) -> np.ndarray:
    """Vehicle time in s as integer ns, the recording's stamps.

    Args:
        t: vehicle time(s), s.

    Returns:
        ``round(t * 1e9)`` (half to even) as int64, the shape of ``t``.
    """
    return np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def time_column(ns: np.ndarray) -> rr.TimeColumn:
    """A `TIMELINE` index column (a duration) for ``send_columns``.

    Args:
        ns: stamps (n,), integer vehicle ns (`time_ns`).

    Returns:
        The ``time`` column, ``timedelta64[ns]``.
    """
    return rr.TimeColumn(TIMELINE, duration=np.asarray(ns).astype("timedelta64[ns]"))


def _suffix(index: int) -> str:
    """The entity suffix of the ``index``-th plan logged ("" for the first)."""
    return "" if index == 0 else f"_{index}"


def planned_path(index: int = 0) -> str:
    """Entity of the ``index``-th plan's static 3D path."""
    return f"/world/plan/path{_suffix(index)}"


def planned_series(quantity: str, axis: str, index: int = 0) -> str:
    """Entity of a planned per-axis series (position, velocity or u)."""
    return f"/series/{quantity}/{axis}/planned{_suffix(index)}"


def sigma_series(index: int = 0) -> str:
    """Entity of the ``index``-th plan's thrust slack sigma."""
    return f"/series/thrust/sigma{_suffix(index)}"


REPLANS_PATH = "/world/plan/replans"
"""Entity of the newest accepted in-flight replan's 3D path (temporal)."""


def replan_series(quantity: str, axis: str) -> str:
    """Entity of the accepted replans' per-axis series (each over its own nodes)."""
    return f"/series/{quantity}/{axis}/replans"


def segments_document(index: int = 0) -> str:
    """Entity of the ``index``-th plan's segment table (JSON)."""
    return f"/metadata/segments{_suffix(index)}"


def _json_default(value: object) -> object:
    """JSON for numpy values, paths, enums and dataclasses (else ``str``)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Enum):
        return value.value
    if is_dataclass(value) and not isinstance(value, type):
        return {k: getattr(value, k) for k in value.__dataclass_fields__}
    return str(value)


def to_json(value: Mapping[str, object]) -> str:
    """``value`` as indented JSON (NaN allowed), as stored in the recording."""
    return json.dumps(value, default=_json_default, indent=2)
