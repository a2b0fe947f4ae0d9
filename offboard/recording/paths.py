"""The recording's layout: timeline, stamps, entity paths, colours, documents.

`offboard.recording.writer.FlightRecorder` writes these entities and
`offboard.recording.reader.read_recording` reads them back; every stamp is
`time_ns` of a vehicle time and every JSON document is `json_document` of a
value (rounded to read, exact beside it).

Frames and units: world frame (x East, y North, z up), SI units (m, m/s,
m/s^2, s); attitudes are drawn and plotted in world/FLU (ZYX Euler angles in
degrees, converted from MAVLink's NED/FRD with `protocol.frames`).

Time: the timeline ``time`` (a duration), in vehicle seconds, stamped in
integer nanoseconds ``round(t * 1e9)`` (`time_ns`) on both the planned and
the flown side, so a tick logged at exactly a node's time has the node's
stamp. A planned node's time is ``(t0 + segment.start_t) + plan.t[k]``.
Every temporal row written after the flight plan also has a second
timeline, ``mission_time``: the same stamp minus the mission segment's
start (the mission file's clock), for reading "a waypoint at 2 s".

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
import math
from collections.abc import Mapping
from dataclasses import is_dataclass
from enum import Enum

import numpy as np
import rerun as rr

TIMELINE = "time"
"""The recording's timeline: vehicle time, a duration in ns."""
MISSION_TIMELINE = "mission_time"
"""The second timeline: time from the mission segment's start (the mission
file's clock: a waypoint at ``time = 2.0`` is at 2 s on it), a duration in
ns; negative before the mission. Stamped once the flight plan is known."""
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


def time_column(ns: np.ndarray, timeline: str = TIMELINE) -> rr.TimeColumn:
    """An index column (a duration) for ``send_columns``.

    Args:
        ns: stamps (n,), integer ns (`time_ns`) on ``timeline``.
        timeline: `TIMELINE` (vehicle time) or `MISSION_TIMELINE`.

    Returns:
        The column, ``timedelta64[ns]``.
    """
    return rr.TimeColumn(timeline, duration=np.asarray(ns).astype("timedelta64[ns]"))


def time_columns(ns: np.ndarray, mission_start_ns: int | None) -> list[rr.TimeColumn]:
    """The index columns of vehicle stamps ``ns`` (integer ns).

    `TIMELINE`, and `MISSION_TIMELINE` (``ns - mission_start_ns``) once the
    mission's start is known (``mission_start_ns`` not None).
    """
    columns = [time_column(ns)]
    if mission_start_ns is not None:
        mission = np.asarray(ns, np.int64) - np.int64(mission_start_ns)
        columns.append(time_column(mission, MISSION_TIMELINE))
    return columns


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
    """``value`` as indented JSON (NaN allowed), at full precision."""
    return json.dumps(value, default=_json_default, indent=2)


EXACT_JSON = "exact_json"
"""The component (beside ``TextDocument:text``) holding a JSON document at
full precision; the text shown in the viewer is `rounded_json`."""


def round_number(x: float) -> float:
    """``x`` to 4 significant digits, but never coarser than 0.001 (mm, ms)."""
    if not math.isfinite(x) or x == 0.0:
        return x
    return round(x, max(3, 3 - math.floor(math.log10(abs(x)))))


def _rounded(value: object) -> object:
    """Every float inside ``value`` (plain JSON data) `round_number`-ed."""
    if isinstance(value, float):
        return round_number(value)
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return value


def rounded_json(value: Mapping[str, object]) -> str:
    """`to_json` of ``value`` with its floats rounded (`round_number`), to read."""
    return json.dumps(_rounded(json.loads(to_json(value))), indent=2)


def json_document(value: Mapping[str, object]) -> list:
    """A JSON document as logged: rounded to read, exact in `EXACT_JSON`.

    Returns:
        The archetypes to log on one entity (static): a ``TextDocument``
        of `rounded_json` (what the viewer shows) and the `to_json` text
        as `EXACT_JSON` (what `offboard.recording.reader` reads back).
    """
    return [
        rr.TextDocument(rounded_json(value)),
        rr.AnyValues(**{EXACT_JSON: to_json(value)}),
    ]
