"""Flight recordings: one Rerun ``.rrd`` per flight, and reading one back.

The only module of the project that imports ``rerun``. `FlightRecorder`
writes a recording (to a file, to a running viewer, or both) with a default
blueprint; `read_recording` reads a file back into numpy arrays
(`RecordedFlight`) with rerun's chunk reader, which also opens files whose
writer was killed (no footer).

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

Never losing data: `log_tick` only buffers (about 20 us). A background
thread sends the buffered ticks as columns (one ``send_columns`` per entity)
and flushes the stream to the file every ``flush_interval_s`` of wall time
(0.25 s; about 10 ms of work per batch at 100 Hz), so a SIGKILL loses at
most about that much: measured 21-252 ms over 16 kills at 100 Hz, and the
file still opens (`read_recording`, the viewer; ``rerun rrd optimize``
adds the missing footer). `close` sends the rest and writes the RRD
footer, so ``rerun rrd verify`` passes; it also runs at interpreter exit
(after Ctrl-C, say) and on SIGTERM, which a recorder maps to
``SystemExit(143)`` while open when SIGTERM has its default disposition
(a handler installed by the caller, like the CLI's, is left alone). With
``viewer_url`` set and no viewer listening, the file is written all the
same, and `close` waits about 5 s for the viewer before giving up.
"""

from __future__ import annotations

import atexit
import dataclasses
import importlib.util
import json
import os
import signal
import subprocess
import sys
import threading
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, is_dataclass
from datetime import timedelta
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb
from numpy.typing import ArrayLike

from offboard.flight_plan import FlightPlan, Segment
from offboard.mission.model import Mission
from offboard.planning import Plan
from protocol.frames import q_world_flu_from_q_ned_frd
from protocol.quaternion import euler_zyx_from_q

TIMELINE = "time"
"""The recording's one timeline: vehicle time, a duration in ns."""
AXES = ("x", "y", "z")
EULER = ("roll", "pitch", "yaw")
THRUST_ARROW_M = 0.05
"""Length of the drawn thrust arrow per m/s^2 of u, m (hover: 0.49 m)."""
DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where a Rerun viewer started with ``rerun`` listens (``--viewer``)."""
FLUSH_TIMEOUT_S = 0.1
"""Longest wait of one flush, s (a viewer that is not running times out)."""
PATH_SAMPLES = 10
"""Points of the drawn planned path per ZOH interval."""
VEHICLE_HALF_SIZE = (0.046, 0.046, 0.012)
"""Half sizes of the drawn airframe, m (a Crazyflie: 92 mm motor to motor)."""

GREEN, DARK_GREEN = (0, 170, 0), (90, 140, 90)
RED, ORANGE, PURPLE, BLUE, GREY = (
    (220, 50, 50),
    (255, 150, 0),
    (150, 60, 200),
    (40, 110, 230),
    (128, 128, 128),
)

FloatArray = np.ndarray


def time_ns(t: float | np.ndarray) -> np.ndarray:
    """Vehicle time in s as integer ns, the recording's stamps.

    Args:
        t: vehicle time(s), s.

    Returns:
        ``round(t * 1e9)`` (half to even) as int64, the shape of ``t``.
    """
    return np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def _time_column(ns: np.ndarray) -> rr.TimeColumn:
    """A ``time`` index column from integer ns."""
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


# ---- the blueprint ----------------------------------------------------------


def _axis_views(quantity: str, unit: str) -> rrb.Vertical:
    """One time-series view per axis of ``/series/<quantity>``."""
    return rrb.Vertical(
        *(
            rrb.TimeSeriesView(
                name=f"{quantity} {a} ({unit})", origin=f"/series/{quantity}/{a}"
            )
            for a in AXES
        ),
        name=quantity,
    )


def flight_blueprint() -> rrb.Blueprint:
    """The default layout: the 3D scene left, time series in tabs right.

    The time panel follows the newest data: live, the views track the
    flight; opened afterwards, they show it at its end.
    """
    path_so_far = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    scene = rrb.Spatial3DView(
        name="flight", origin="/world", overrides={"/world/flown/path": path_so_far}
    )
    tracking = rrb.Vertical(
        rrb.TimeSeriesView(name="tracking error (m)", origin="/series/error"),
        rrb.TimeSeriesView(name="thrust |u| vs sigma (m/s^2)", origin="/series/thrust"),
        rrb.TimeSeriesView(
            name="thrust (normalized)", origin="/series/thrust_normalized"
        ),
        name="tracking",
    )
    attitude = rrb.Vertical(
        *(
            rrb.TimeSeriesView(name=f"{e} (deg)", origin=f"/series/attitude/{e}")
            for e in EULER
        ),
        name="attitude",
    )
    metadata = rrb.Vertical(
        rrb.TextDocumentView(name="outcome", origin="/metadata/outcome"),
        rrb.TextDocumentView(name="mission", origin="/metadata/mission"),
        rrb.TextDocumentView(name="info", origin="/metadata/info"),
        name="metadata",
    )
    tabs = rrb.Tabs(
        _axis_views("position", "m"),
        _axis_views("velocity", "m/s"),
        tracking,
        attitude,
        _axis_views("u", "m/s^2"),
        metadata,
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, tabs, column_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE, play_state="following"),
        collapse_panels=True,
    )


# ---- static geometry ---------------------------------------------------------


def _scene_box(mission: Mission) -> tuple[FloatArray, FloatArray]:
    """The room with free (infinite) bounds replaced by the mission's extent, m."""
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


def _boxes(lower: FloatArray, upper: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centres and half sizes of boxes given by corners (..., 3), m."""
    return (lower + upper) / 2, (upper - lower) / 2


def _waypoint_points(mission: Mission, room: tuple) -> tuple[FloatArray, list[str]]:
    """Waypoint positions (free components at the room's centre) and labels."""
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


# ---- planned samples -----------------------------------------------------------


@dataclass(frozen=True)
class _Block:
    """Samples of one segment: times (ns) and values (rows), with a priority."""

    ns: np.ndarray
    values: np.ndarray
    priority: int


def _priority(segment: Segment) -> int:
    """Who keeps a shared boundary stamp: mission > other plans > holds."""
    if segment.plan is None:
        return 0
    return 2 if segment.name == "mission" else 1


def _segment_samples(
    segment: Segment, t0: float, gravity: np.ndarray
) -> tuple[_Block, _Block]:
    """(state block [p, v], input block [u, sigma]) of one segment."""
    start = t0 + segment.start_t
    prio = _priority(segment)
    if segment.plan is not None:
        p = segment.plan
        ns = time_ns(start + p.t)
        state = np.hstack([p.position, p.velocity])
        inputs = np.hstack([p.accel, p.sigma[:, None]])
        return _Block(ns, state, prio), _Block(ns[:-1], inputs, prio)
    vel = np.zeros(3) if segment.hold_velocity is None else segment.hold_velocity
    pos = np.array(
        [segment.hold_position, segment.hold_position + vel * segment.duration]
    )
    ns = time_ns(start + np.array([0.0, segment.duration]))
    state = np.hstack([pos, np.tile(vel, (2, 1))])
    u = -np.asarray(gravity, dtype=float)
    inputs = np.hstack([u, [np.linalg.norm(u)]])[None, :]
    return _Block(ns, state, prio), _Block(ns[:1], inputs, prio)


def _join(blocks: Sequence[_Block]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate blocks; a stamp shared at a boundary is kept once.

    The block of higher priority keeps it (the mission's nodes survive
    exactly); at equal priority the later block does.
    """
    kept: list[_Block] = []
    for b in blocks:
        if kept and len(kept[-1].ns) and len(b.ns) and kept[-1].ns[-1] == b.ns[0]:
            if kept[-1].priority > b.priority:
                b = _Block(b.ns[1:], b.values[1:], b.priority)
            else:
                a = kept[-1]
                kept[-1] = _Block(a.ns[:-1], a.values[:-1], a.priority)
        kept.append(b)
    ns = np.concatenate([b.ns for b in kept])
    values = np.concatenate([b.values for b in kept])
    return ns, values


def _segment_table(flight: FlightPlan, t0: float) -> list[dict[str, object]]:
    """Name, start and end (vehicle s) of every segment."""
    return [
        {"name": s.name, "start_s": t0 + s.start_t, "end_s": t0 + s.end_t}
        for s in flight.segments
    ]


def _dense_path(segment: Segment) -> FloatArray:
    """The planned positions of one segment, finely sampled (n, 3), m."""
    if segment.plan is None:
        vel = np.zeros(3) if segment.hold_velocity is None else segment.hold_velocity
        return np.array(
            [segment.hold_position, segment.hold_position + vel * segment.duration]
        )
    p = segment.plan
    tau = np.linspace(0.0, p.tf, PATH_SAMPLES * p.steps + 1)
    return p.sample(tau)[0]


# ---- flown ticks --------------------------------------------------------------


@dataclass(frozen=True)
class _Tick:
    """One tick as given to `FlightRecorder.log_tick` (world frame, SI)."""

    ns: int
    ref_position: FloatArray
    ref_velocity: FloatArray
    est_position: FloatArray
    est_velocity: FloatArray
    u_world: FloatArray
    thrust: float
    q_cmd: FloatArray
    vehicle_position: FloatArray | None
    vehicle_velocity: FloatArray | None
    q_vehicle: FloatArray | None
    error_m: float


def _vec(value: ArrayLike, n: int = 3) -> FloatArray:
    """``value`` as a float copy of shape (n,)."""
    return np.array(value, dtype=float).reshape(n)


def _optional(value: ArrayLike | None, n: int = 3) -> FloatArray | None:
    """`_vec` of ``value``, or None."""
    return None if value is None else _vec(value, n)


def euler_world_deg(q_ned_frd: np.ndarray) -> FloatArray:
    """World/FLU ZYX Euler angles of MAVLink attitudes, deg.

    Args:
        q_ned_frd: attitudes [w, x, y, z], body FRD -> NED, (n, 4).

    Returns:
        (n, 3) roll, pitch, yaw of ``q_world_flu``, deg (yaw from East,
        counter-clockwise).
    """
    q_world = q_world_flu_from_q_ned_frd(np.asarray(q_ned_frd, dtype=float))
    return np.degrees([euler_zyx_from_q(q) for q in q_world.reshape(-1, 4)])


def _xyzw_world(q_ned_frd: np.ndarray) -> FloatArray:
    """``q_world_flu`` in rerun's [x, y, z, w] order, (n, 4)."""
    q = q_world_flu_from_q_ned_frd(np.asarray(q_ned_frd, dtype=float))
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return q[..., [1, 2, 3, 0]]


def _flown_styles() -> list[tuple[str, str, tuple[int, int, int]]]:
    """(entity, legend name, colour) of every flown series."""
    styles = []
    for q in ("position", "velocity"):
        for a in AXES:
            styles.append((f"/series/{q}/{a}/flown", f"{a} estimate", RED))
            styles.append((f"/series/{q}/{a}/vehicle", f"{a} vehicle", ORANGE))
    for a, color in zip(AXES, (RED, GREEN, BLUE), strict=True):
        styles.append((f"/series/u/{a}/commanded", f"u{a} commanded", PURPLE))
        styles.append((f"/series/error/{a}", f"e{a}", color))
    for e in EULER:
        styles.append((f"/series/attitude/{e}/commanded", f"{e} commanded", PURPLE))
        styles.append((f"/series/attitude/{e}/measured", f"{e} measured", RED))
    styles.append(("/series/error/norm", "|e|", GREY))
    styles.append(("/series/thrust/commanded", "|u| commanded", PURPLE))
    styles.append(("/series/thrust_normalized/commanded", "thrust 0..1", PURPLE))
    return styles


# ---- the recorder ---------------------------------------------------------------


class FlightRecorder:
    """Writes one flight's recording; see the module docstring.

    With neither ``path`` nor ``viewer_url`` every method does nothing, so
    a caller can always hold one.
    """

    def __init__(
        self,
        path: Path | None,
        *,
        viewer_url: str | None = None,
        application_id: str = "lcvx-offboard",
        flush_interval_s: float = 0.25,
    ):
        """Open the sinks and start the flush thread.

        Args:
            path: the ``.rrd`` file to write (overwritten), or None.
            viewer_url: a running viewer's gRPC URL to stream to as well,
                e.g. ``rerun+http://127.0.0.1:9876/proxy``, or None.
            application_id: the recording's application id.
            flush_interval_s: wall-time period of sending and flushing, s;
                after a SIGKILL at most about this much is missing.
        """
        self.path = None if path is None else Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self._ticks: list[_Tick] = []
        self._replans: list[tuple[float, Plan, float]] = []
        self._buffer_lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._plans = 0
        self._last_path_point: FloatArray | None = None
        self._flush_failed = False
        self._closed = False
        self._previous_sigterm: object = None
        self._rec: rr.RecordingStream | None = None
        if self.path is None and viewer_url is None:
            self._closed = True
            return
        self._rec = self._open(application_id, viewer_url)
        self._log_styles()
        self._thread = threading.Thread(
            target=self._flush_loop, name="flight-recorder", daemon=True
        )
        self._thread.start()
        atexit.register(self.close)
        self._map_sigterm()

    def _open(self, application_id: str, viewer_url: str | None) -> rr.RecordingStream:
        """A recording stream with its sinks and the default blueprint."""
        batcher = rr.ChunkBatcherConfig(
            flush_tick=timedelta(seconds=self.flush_interval_s)
        )
        rec = rr.RecordingStream(application_id, batcher_config=batcher)
        sinks: list[Any] = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(self.path)))
        if viewer_url is not None:
            sinks.append(rr.GrpcSink(viewer_url))
        rec.set_sinks(*sinks, default_blueprint=flight_blueprint())
        rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        return rec

    @property
    def recording_id(self) -> str | None:
        """The recording's id (None when recording nothing)."""
        return None if self._rec is None else self._rec.get_recording_id()

    # ---- static and planned ----------------------------------------------------

    def log_mission(
        self, mission: Mission, mission_text: str, metadata: Mapping[str, object]
    ) -> None:
        """The room, corridors, waypoints, the mission file and the metadata.

        Args:
            mission: the mission flown (world frame, m).
            mission_text: the mission file's contents (TOML).
            metadata: JSON-able facts (vehicle profile, planner statistics,
                configuration, ...), stored as a JSON text document.
        """
        rec = self._rec
        if rec is None or self._closed:
            return
        rec.send_recording_name(mission.name)
        room = _scene_box(mission)
        centre, half = _boxes(*room)
        rec.log(
            "/world/room",
            rr.Boxes3D(
                centers=[centre],
                half_sizes=[half],
                colors=[GREY],
                labels=[mission.name],
                fill_mode=rr.components.FillMode.MajorWireframe,
            ),
            static=True,
        )
        if mission.corridors:
            lower = np.array([np.clip(c.lower, *room) for c in mission.corridors])
            upper = np.array([np.clip(c.upper, *room) for c in mission.corridors])
            centres, halves = _boxes(lower, upper)
            labels = [
                c.name or f"corridor {i}" for i, c in enumerate(mission.corridors)
            ]
            rec.log(
                "/world/corridors",
                rr.Boxes3D(
                    centers=centres,
                    half_sizes=halves,
                    colors=[(*BLUE, 50)],
                    labels=labels,
                    fill_mode=rr.components.FillMode.TransparentFillMajorWireframe,
                ),
                static=True,
            )
        points, labels = _waypoint_points(mission, room)
        if len(points):
            rec.log(
                "/world/waypoints",
                rr.Points3D(points, radii=0.05, colors=[(255, 200, 0)], labels=labels),
                static=True,
            )
        rec.log("/metadata/mission", rr.TextDocument(mission_text), static=True)
        rec.log("/metadata/info", rr.TextDocument(to_json(metadata)), static=True)
        self._flush()

    def log_flight_plan(self, flight: FlightPlan, t0: float) -> None:
        """Every segment's planned path and series, one call per series.

        Args:
            flight: the flight plan (world frame, SI).
            t0: vehicle time of the flight's start (flight time 0), s; a
                node's stamp is ``time_ns((t0 + segment.start_t) + plan.t[k])``.
                A hold is two samples (start and end) with u = -g.
        """
        rec = self._rec
        if rec is None or self._closed:
            return
        index, self._plans = self._plans, self._plans + 1
        blocks = [_segment_samples(s, t0, flight.gravity) for s in flight.segments]
        ns, state = _join([b[0] for b in blocks])
        u_ns, inputs = _join([b[1] for b in blocks])
        with self._send_lock:
            self._log_plan_styles(index)
            self._log_plan_path(flight, index)
            for i, a in enumerate(AXES):
                self._scalars(planned_series("position", a, index), ns, state[:, i])
                self._scalars(planned_series("velocity", a, index), ns, state[:, 3 + i])
                self._scalars(planned_series("u", a, index), u_ns, inputs[:, i])
            self._scalars(sigma_series(index), u_ns, inputs[:, 3])
            self._rec.log(
                segments_document(index),
                rr.TextDocument(to_json({"segments": _segment_table(flight, t0)})),
                static=True,
            )
            self._flush()

    def _log_plan_path(self, flight: FlightPlan, index: int) -> None:
        """The static 3D path, one strip per segment."""
        strips = [_dense_path(s) for s in flight.segments]
        colors = [GREEN if s.name == "mission" else DARK_GREEN for s in flight.segments]
        labels = [s.name for s in flight.segments]
        self._rec.log(
            planned_path(index),
            rr.LineStrips3D(strips, colors=colors, radii=0.01, labels=labels),
            static=True,
        )

    # ---- the flight ---------------------------------------------------------

    def log_tick(
        self,
        t: float,
        *,
        ref_position: ArrayLike,
        ref_velocity: ArrayLike,
        est_position: ArrayLike,
        est_velocity: ArrayLike,
        setpoint_u_world: ArrayLike,
        thrust_normalized: float,
        q_ned_frd_cmd: ArrayLike,
        vehicle_position: ArrayLike | None = None,
        vehicle_velocity: ArrayLike | None = None,
        q_ned_frd_vehicle: ArrayLike | None = None,
        error_m: float,
    ) -> None:
        """One guidance tick; buffered, sent and flushed within flush_interval_s.

        Args:
            t: vehicle time, s (stamped as `time_ns` of it).
            ref_position: reference position (3,), world, m.
            ref_velocity: reference velocity (3,), world, m/s.
            est_position: estimated position (3,), world, m.
            est_velocity: estimated velocity (3,), world, m/s.
            setpoint_u_world: commanded specific force u (3,), world, m/s^2.
            thrust_normalized: MAVLink collective thrust, 0..1.
            q_ned_frd_cmd: commanded attitude [w, x, y, z], FRD -> NED.
            vehicle_position: the vehicle's own position (3,), world, m.
            vehicle_velocity: the vehicle's own velocity (3,), world, m/s.
            q_ned_frd_vehicle: measured attitude [w, x, y, z], FRD -> NED.
            error_m: the tracking error the runner acts on, m.
        """
        if self._closed:
            return
        tick = _Tick(
            int(time_ns(t)),
            _vec(ref_position),
            _vec(ref_velocity),
            _vec(est_position),
            _vec(est_velocity),
            _vec(setpoint_u_world),
            float(thrust_normalized),
            _vec(q_ned_frd_cmd, 4),
            _optional(vehicle_position),
            _optional(vehicle_velocity),
            _optional(q_ned_frd_vehicle, 4),
            float(error_m),
        )
        with self._buffer_lock:
            self._ticks.append(tick)

    def log_replan(self, t: float, plan: Plan, start_t: float) -> None:
        """An accepted in-flight replan; buffered and sent with the ticks.

        The 3D path goes to `REPLANS_PATH` at ``t`` (the viewer shows the
        plan in force at any time), its position, velocity and u series to
        `replan_series` at its own node stamps (later replans overwrite the
        overlap, so the series show how the plan evolved).

        Args:
            t: vehicle time the replan was accepted, s.
            plan: the plan of the rest of the mission (world frame, SI).
            start_t: vehicle time of the plan's t = 0, s.
        """
        if self._closed:
            return
        with self._buffer_lock:
            self._replans.append((t, plan, start_t))

    def _send_replan(self, t: float, plan: Plan, start_t: float) -> None:
        self._rec.set_time(TIMELINE, duration=np.timedelta64(int(time_ns(t)), "ns"))
        self._rec.log(
            REPLANS_PATH, rr.LineStrips3D([plan.position], colors=[ORANGE], radii=0.006)
        )
        ns = time_ns(start_t + plan.t)
        for i, a in enumerate(AXES):
            self._scalars(replan_series("position", a), ns, plan.position[:, i])
            self._scalars(replan_series("velocity", a), ns, plan.velocity[:, i])
            self._scalars(replan_series("u", a), ns[:-1], plan.accel[:, i])

    def log_outcome(self, summary: Mapping[str, object]) -> None:
        """The flight summary (JSON) at ``/metadata/outcome``; sent at once."""
        if self._rec is None or self._closed:
            return
        self.drain()
        self._rec.log(
            "/metadata/outcome", rr.TextDocument(to_json(summary)), static=True
        )
        self._flush()

    def drain(self) -> None:
        """Send the buffered ticks and flush now (the flush thread does this too)."""
        if self._rec is None:
            return
        with self._buffer_lock:
            ticks, self._ticks = self._ticks, []
            replans, self._replans = self._replans, []
        with self._send_lock:
            if ticks:
                self._send_ticks(ticks)
            for replan in replans:
                self._send_replan(*replan)
            self._flush()

    def close(self) -> None:
        """Send everything, write the footer and close the sinks; idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        try:
            self.drain()
        finally:
            self._rec.disconnect()  # writes the footer
            atexit.unregister(self.close)
            self._restore_sigterm()

    def __enter__(self) -> FlightRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- internals ---------------------------------------------------------------

    def _flush_loop(self) -> None:
        """Every flush_interval_s of wall time: send the ticks, flush to disk."""
        while not self._stop.wait(self.flush_interval_s):
            try:
                self.drain()
            except Exception as exc:  # noqa: BLE001 - keep flushing whatever happens
                self._warn_once(exc)

    def _flush(self) -> None:
        """Push everything logged so far to the sinks (a dead viewer times out)."""
        try:
            self._rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:  # the file is written; only the viewer lags
            self._warn_once(exc)

    def _warn_once(self, exc: Exception) -> None:
        """One RuntimeWarning for the first failure; later ones are quiet."""
        if not self._flush_failed:
            self._flush_failed = True
            warnings.warn(f"flight recorder: {exc}", RuntimeWarning, stacklevel=3)

    def _scalars(self, entity: str, ns: np.ndarray, values: np.ndarray) -> None:
        """One column of scalars (n,) or (n, k) at stamps ``ns``."""
        self._rec.send_columns(
            entity,
            indexes=[_time_column(ns)],
            columns=rr.Scalars.columns(scalars=values),
        )

    def _send_ticks(self, ticks: list[_Tick]) -> None:
        """All per-tick series of a batch, one ``send_columns`` per entity."""
        ns = np.array([k.ns for k in ticks], dtype=np.int64)
        est_p = np.array([k.est_position for k in ticks])
        est_v = np.array([k.est_velocity for k in ticks])
        ref_p = np.array([k.ref_position for k in ticks])
        u = np.array([k.u_world for k in ticks])
        for i, a in enumerate(AXES):
            self._scalars(f"/series/position/{a}/flown", ns, est_p[:, i])
            self._scalars(f"/series/velocity/{a}/flown", ns, est_v[:, i])
            self._scalars(f"/series/u/{a}/commanded", ns, u[:, i])
            self._scalars(f"/series/error/{a}", ns, ref_p[:, i] - est_p[:, i])
        self._scalars("/series/error/norm", ns, np.array([k.error_m for k in ticks]))
        self._scalars("/series/thrust/commanded", ns, np.linalg.norm(u, axis=1))
        self._scalars(
            "/series/thrust_normalized/commanded",
            ns,
            np.array([k.thrust for k in ticks]),
        )
        self._scalars("/flight/reference/position", ns, ref_p)
        self._scalars(
            "/flight/reference/velocity", ns, np.array([k.ref_velocity for k in ticks])
        )
        q_cmd = np.array([k.q_cmd for k in ticks])
        self._send_attitude("commanded", ns, q_cmd)
        self._send_vehicle(ticks, ns, est_p, q_cmd)
        self._send_scene(ns, est_p, ref_p, u)

    def _send_attitude(self, kind: str, ns: np.ndarray, q: np.ndarray) -> None:
        """Roll, pitch and yaw series (deg) of attitudes ``q`` (n, 4) NED/FRD."""
        angles = euler_world_deg(q)
        for i, e in enumerate(EULER):
            self._scalars(f"/series/attitude/{e}/{kind}", ns, angles[:, i])

    def _send_vehicle(
        self, ticks: list[_Tick], ns: np.ndarray, est_p: np.ndarray, q_cmd: np.ndarray
    ) -> None:
        """The vehicle's own states (where given) and its 3D pose."""
        pos = [k.vehicle_position for k in ticks]
        vel = [k.vehicle_velocity for k in ticks]
        att = [k.q_vehicle for k in ticks]
        for name, values in (("position", pos), ("velocity", vel)):
            rows = [i for i, v in enumerate(values) if v is not None]
            if rows:
                stacked = np.array([values[i] for i in rows])
                for j, a in enumerate(AXES):
                    self._scalars(
                        f"/series/{name}/{a}/vehicle", ns[rows], stacked[:, j]
                    )
        measured = [i for i, q in enumerate(att) if q is not None]
        if measured:
            self._send_attitude(
                "measured", ns[measured], np.array([att[i] for i in measured])
            )
        where = np.array(
            [p if p is not None else e for p, e in zip(pos, est_p, strict=True)]
        )
        q = np.array(
            [a if a is not None else c for a, c in zip(att, q_cmd, strict=True)]
        )
        self._rec.send_columns(
            "/world/vehicle",
            indexes=[_time_column(ns)],
            columns=rr.Transform3D.columns(
                translation=where, quaternion=_xyzw_world(q)
            ),
        )

    def _send_scene(
        self, ns: np.ndarray, est_p: np.ndarray, ref_p: np.ndarray, u: np.ndarray
    ) -> None:
        """Thrust arrow, reference point and the flown path's new strip."""
        n = len(ns)
        index = [_time_column(ns)]
        self._rec.send_columns(
            "/world/thrust",
            indexes=index,
            columns=rr.Arrows3D.columns(
                origins=est_p,
                vectors=THRUST_ARROW_M * u,
                colors=np.tile(PURPLE, (n, 1)),
            ),
        )
        self._rec.send_columns(
            "/world/reference",
            indexes=index,
            columns=rr.Points3D.columns(
                positions=ref_p, radii=np.full(n, 0.02), colors=np.tile(GREEN, (n, 1))
            ),
        )
        strip = (
            est_p
            if self._last_path_point is None
            else np.vstack([self._last_path_point, est_p])
        )
        self._last_path_point = est_p[-1]
        self._rec.send_columns(
            "/world/flown/path",
            indexes=[_time_column(ns[-1:])],
            columns=rr.LineStrips3D.columns(strips=[strip], colors=[RED], radii=[0.01]),
        )

    def _log_styles(self) -> None:
        """Names and colours of the flown series, and the airframe (static)."""
        rec = self._rec
        for entity, name, color in _flown_styles():
            rec.log(entity, rr.SeriesLines(names=[name], colors=[color]), static=True)
        rec.log("/world/vehicle", rr.TransformAxes3D(0.1), static=True)
        rec.log(
            "/world/vehicle/body",
            rr.Boxes3D(half_sizes=[VEHICLE_HALF_SIZE], colors=[ORANGE]),
            static=True,
        )

    def _log_plan_styles(self, index: int) -> None:
        """Names and colours of the planned series of the ``index``-th plan."""
        tag = "planned" if index == 0 else f"replanned {index}"
        color = GREEN if index == 0 else BLUE
        for q in ("position", "velocity", "u"):
            for a in AXES:
                self._rec.log(
                    planned_series(q, a, index),
                    rr.SeriesLines(names=[f"{a} {tag}"], colors=[color]),
                    static=True,
                )
        self._rec.log(
            sigma_series(index),
            rr.SeriesLines(names=[f"sigma {tag}"], colors=[color]),
            static=True,
        )

    def _map_sigterm(self) -> None:
        """SIGTERM -> SystemExit(143) while open, if its disposition is default."""
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            return
        signal.signal(signal.SIGTERM, _exit_on_sigterm)
        self._previous_sigterm = signal.SIG_DFL

    def _restore_sigterm(self) -> None:
        """Undo `_map_sigterm` unless someone installed another handler since."""
        if self._previous_sigterm is None:
            return
        if threading.current_thread() is not threading.main_thread():
            return
        if signal.getsignal(signal.SIGTERM) is _exit_on_sigterm:
            signal.signal(signal.SIGTERM, self._previous_sigterm)
        self._previous_sigterm = None


def _exit_on_sigterm(signum: int, _frame: object) -> None:
    """Unwind like Ctrl-C would, so that the recording gets its footer."""
    raise SystemExit(128 + signum)


# ---- reading back ----------------------------------------------------------------

_SCALARS = "Scalars:scalars"


@dataclass(frozen=True)
class RecordedSegment:
    """One segment of a recorded flight plan (vehicle s)."""

    name: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class RecordedFlight:
    """A recording read back (world frame, SI; times in vehicle s).

    Attributes:
        application_id, recording_id: the recording's identity.
        has_footer: the writer closed the file (False after a SIGKILL).
        entity_paths: every entity with data in the recording.
        rows: rows per entity (temporal rows, or static rows if only static).
        planned_t, planned_t_ns: node times (M,), s and ns.
        planned_position, planned_velocity: (M, 3), m and m/s.
        planned_u_t, planned_u_t_ns: interval start times (K,), s and ns.
        planned_u: ZOH u (K, 3), m/s^2; planned_sigma: (K,), m/s^2.
        flown_t, flown_t_ns: tick times (n,), s and ns.
        flown_position, flown_velocity: the estimate (n, 3), m and m/s.
        reference_position, reference_velocity: (n, 3), m and m/s.
        commanded_u: (n, 3), m/s^2; thrust: normalized (n,), 0..1.
        error_m: (n,), m; attitude_commanded_deg: (n, 3) roll, pitch, yaw.
        vehicle_t, vehicle_position: the vehicle's own (j,), s and (j, 3), m.
        vehicle_velocity_t, vehicle_velocity: (i,), s and (i, 3), m/s.
        attitude_measured_t, attitude_measured_deg: (h,), s and (h, 3), deg.
        segments: the flown plan's segments (later plans replace earlier).
        planned_path: the first plan's 3D strips, one (p, 3) array per segment.
        room: (2, 3) lower and upper corner as drawn (free bounds clipped), m.
        corridors: (c, 2, 3) lower and upper corners as drawn, m.
        waypoints: (w, 3) as drawn (a free component at the room centre), m.
        mission_text: the mission file's text ("" if absent).
        metadata: the JSON given to `FlightRecorder.log_mission`.
        outcome: the JSON given to `FlightRecorder.log_outcome`, or None.
    """

    application_id: str
    recording_id: str
    has_footer: bool
    entity_paths: tuple[str, ...]
    rows: dict[str, int]
    planned_t: FloatArray
    planned_t_ns: np.ndarray
    planned_position: FloatArray
    planned_velocity: FloatArray
    planned_u_t: FloatArray
    planned_u_t_ns: np.ndarray
    planned_u: FloatArray
    planned_sigma: FloatArray
    flown_t: FloatArray
    flown_t_ns: np.ndarray
    flown_position: FloatArray
    flown_velocity: FloatArray
    reference_position: FloatArray
    reference_velocity: FloatArray
    commanded_u: FloatArray
    thrust: FloatArray
    error_m: FloatArray
    attitude_commanded_deg: FloatArray
    vehicle_t: FloatArray
    vehicle_position: FloatArray
    vehicle_velocity_t: FloatArray
    vehicle_velocity: FloatArray
    attitude_measured_t: FloatArray
    attitude_measured_deg: FloatArray
    segments: tuple[RecordedSegment, ...]
    planned_path: tuple[FloatArray, ...]
    room: FloatArray
    corridors: FloatArray
    waypoints: FloatArray
    mission_text: str
    metadata: dict[str, object]
    outcome: dict[str, object] | None


@dataclass
class _Entity:
    """One entity's data: scalar parts (ns, (n, k) values) and static rows."""

    ns: list[np.ndarray] = field(default_factory=list)
    scalars: list[np.ndarray] = field(default_factory=list)
    static: dict[str, list] = field(default_factory=dict)
    rows: int = 0

    def series(self) -> tuple[np.ndarray, FloatArray]:
        """(ns, values) sorted by time; of equal stamps the last is kept."""
        if not self.scalars:
            return np.zeros(0, np.int64), np.zeros((0, 0))
        ns, values = np.concatenate(self.ns), np.concatenate(self.scalars)
        order = np.argsort(ns, kind="stable")
        ns, values = ns[order], values[order]
        last = np.append(ns[1:] != ns[:-1], True)
        return ns[last], values[last]


def _scalar_rows(column: pa.Array) -> np.ndarray:
    """A ``list<double>`` column of equal-length lists as an (n, k) array."""
    flat = column.flatten().to_numpy(zero_copy_only=False).astype(float)
    return flat.reshape(len(column), -1) if len(column) else np.zeros((0, 1))


def _add_chunk(entity: _Entity, chunk: rr.chunk.Chunk) -> None:
    """Take the static rows or the ``time``-stamped scalars of one chunk."""
    batch = chunk.to_record_batch()
    names = batch.schema.names
    if chunk.is_static:
        for n in (n for n in names if ":" in n):
            entity.static[n] = batch.column(n).to_pylist()
        return
    if TIMELINE not in names:
        return
    entity.rows += batch.num_rows
    if _SCALARS in names:
        entity.ns.append(batch.column(TIMELINE).cast(pa.int64()).to_numpy())
        entity.scalars.append(_scalar_rows(batch.column(_SCALARS)))


def _load(path: Path) -> tuple[dict[str, _Entity], rr.chunk.StoreEntry, bool]:
    """All chunks of the first recording store by entity, and the footer flag."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="RRD file has no footer")
        reader = rr.chunk.RrdReader(path)
    recordings = reader.recordings()
    if not recordings:
        raise ValueError(f"{path}: no recording in the file")
    try:
        reader.store(store=recordings[0])
        has_footer = True
    except (RuntimeError, ValueError):
        has_footer = False
    entities: dict[str, _Entity] = {}
    for chunk in reader.stream(store=recordings[0]):
        if not chunk.entity_path.startswith("/__") and not chunk.is_empty:
            _add_chunk(entities.setdefault(chunk.entity_path, _Entity()), chunk)
    return entities, recordings[0], has_footer


def _stacked(
    entities: Mapping[str, _Entity], names: Sequence[str]
) -> tuple[np.ndarray, FloatArray]:
    """Series side by side on the stamps all of them have: (ns, (n, sum k)).

    A killed writer may leave a batch on some entities only; its stamps are
    dropped. Missing entities give empty results.
    """
    parts = [entities[n].series() if n in entities else None for n in names]
    if any(p is None or not len(p[0]) for p in parts):
        return np.zeros(0, np.int64), np.zeros((0, 0))
    common = parts[0][0]
    for ns, _ in parts[1:]:
        common = np.intersect1d(common, ns)
    return common, np.hstack([v[np.isin(ns, common)] for ns, v in parts])


def _plan_merge(
    entities: Mapping[str, _Entity], names_by_plan: Sequence[Sequence[str]]
) -> tuple[np.ndarray, FloatArray]:
    """Plans 0, 1, ... merged: each replaces the earlier ones from its start."""
    ns, values = _stacked(entities, names_by_plan[0])
    for names in names_by_plan[1:]:
        later_ns, later = _stacked(entities, names)
        if len(later_ns):
            keep = ns < later_ns[0]
            ns = np.concatenate([ns[keep], later_ns])
            values = np.vstack([values[keep], later]) if len(ns) else later
    return ns, values


def _columns(values: FloatArray, start: int, stop: int, n: int) -> FloatArray:
    """Columns ``start:stop`` of ``values``, or an empty (0, stop - start)."""
    if not n:
        return np.zeros((0, stop - start))
    return values[:, start:stop]


def _text(entities: Mapping[str, _Entity], entity: str) -> str | None:
    """A static text document's text, or None."""
    cols = entities.get(entity)
    rows = None if cols is None else cols.static.get("TextDocument:text")
    return rows[-1][0] if rows and rows[-1] else None


def _static(entities: Mapping[str, _Entity], entity: str, component: str) -> list:
    """The instances of a static component (empty if absent)."""
    cols = entities.get(entity)
    rows = None if cols is None else cols.static.get(component)
    return list(rows[-1]) if rows and rows[-1] is not None else []


def _planned(entities: Mapping[str, _Entity]) -> dict[str, object]:
    """The planned fields of `RecordedFlight`."""
    plans = range(
        max(1, sum(1 for e in entities if e.startswith("/metadata/segments")))
    )
    quantities = ("position", "velocity")
    ns, state = _plan_merge(
        entities,
        [[planned_series(q, a, k) for q in quantities for a in AXES] for k in plans],
    )
    u_ns, inputs = _plan_merge(
        entities,
        [[planned_series("u", a, k) for a in AXES] + [sigma_series(k)] for k in plans],
    )
    return {
        "planned_t": ns / 1e9,
        "planned_t_ns": ns,
        "planned_position": _columns(state, 0, 3, len(ns)),
        "planned_velocity": _columns(state, 3, 6, len(ns)),
        "planned_u_t": u_ns / 1e9,
        "planned_u_t_ns": u_ns,
        "planned_u": _columns(inputs, 0, 3, len(u_ns)),
        "planned_sigma": _columns(inputs, 3, 4, len(u_ns)).reshape(-1),
        "segments": _segments(entities, plans),
    }


def _segments(
    entities: Mapping[str, _Entity], plans: range
) -> tuple[RecordedSegment, ...]:
    """The segment tables of all plans, later plans replacing earlier ones."""
    merged: list[RecordedSegment] = []
    for k in plans:
        text = _text(entities, segments_document(k))
        table = [] if text is None else json.loads(text)["segments"]
        later = [RecordedSegment(s["name"], s["start_s"], s["end_s"]) for s in table]
        if later:
            cut = later[0].start_s
            merged = [
                dataclasses.replace(s, end_s=min(s.end_s, cut))
                for s in merged
                if s.start_s < cut
            ]
        merged += later
    return tuple(merged)


_FLOWN = (
    [f"/series/{q}/{a}/flown" for q in ("position", "velocity") for a in AXES]
    + ["/flight/reference/position", "/flight/reference/velocity"]
    + [f"/series/u/{a}/commanded" for a in AXES]
    + ["/series/thrust_normalized/commanded", "/series/error/norm"]
    + [f"/series/attitude/{e}/commanded" for e in EULER]
)


def _flown(entities: Mapping[str, _Entity]) -> dict[str, object]:
    """The per-tick fields of `RecordedFlight`."""
    ns, v = _stacked(entities, _FLOWN)
    n = len(ns)
    optional = {}
    for key, names in (
        ("vehicle", [f"/series/position/{a}/vehicle" for a in AXES]),
        ("vehicle_velocity", [f"/series/velocity/{a}/vehicle" for a in AXES]),
        ("attitude_measured", [f"/series/attitude/{e}/measured" for e in EULER]),
    ):
        o_ns, o = _stacked(entities, names)
        optional[f"{key}_t"] = o_ns / 1e9
        optional[key] = _columns(o, 0, 3, len(o_ns))
    return {
        "flown_t": ns / 1e9,
        "flown_t_ns": ns,
        "flown_position": _columns(v, 0, 3, n),
        "flown_velocity": _columns(v, 3, 6, n),
        "reference_position": _columns(v, 6, 9, n),
        "reference_velocity": _columns(v, 9, 12, n),
        "commanded_u": _columns(v, 12, 15, n),
        "thrust": _columns(v, 15, 16, n).reshape(-1),
        "error_m": _columns(v, 16, 17, n).reshape(-1),
        "attitude_commanded_deg": _columns(v, 17, 20, n),
        "vehicle_t": optional["vehicle_t"],
        "vehicle_position": optional["vehicle"],
        "vehicle_velocity_t": optional["vehicle_velocity_t"],
        "vehicle_velocity": optional["vehicle_velocity"],
        "attitude_measured_t": optional["attitude_measured_t"],
        "attitude_measured_deg": optional["attitude_measured"],
    }


def _corners(entities: Mapping[str, _Entity], entity: str) -> FloatArray:
    """(b, 2, 3) lower and upper corners of a static Boxes3D, m."""
    centres = np.array(_static(entities, entity, "Boxes3D:centers"), float)
    halves = np.array(_static(entities, entity, "Boxes3D:half_sizes"), float)
    if not len(centres):
        return np.zeros((0, 2, 3))
    return np.stack([centres - halves, centres + halves], axis=1)


def _scene(entities: Mapping[str, _Entity]) -> dict[str, object]:
    """The static scene and documents of `RecordedFlight`."""
    strips = _static(entities, planned_path(0), "LineStrips3D:strips")
    room = _corners(entities, "/world/room")
    waypoints = _static(entities, "/world/waypoints", "Points3D:positions")
    info = _text(entities, "/metadata/info")
    outcome = _text(entities, "/metadata/outcome")
    return {
        "planned_path": tuple(np.array(s, float).reshape(-1, 3) for s in strips),
        "room": room[0] if len(room) else np.zeros((0, 3)),
        "corridors": _corners(entities, "/world/corridors"),
        "waypoints": np.array(waypoints, float).reshape(-1, 3),
        "mission_text": _text(entities, "/metadata/mission") or "",
        "metadata": json.loads(info) if info else {},
        "outcome": json.loads(outcome) if outcome else None,
    }


def read_recording(path: str | Path) -> RecordedFlight:
    """Read a recording written by `FlightRecorder` (killed writers included).

    Args:
        path: the ``.rrd`` file.

    Returns:
        The flight's arrays; series missing from the file are empty.

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file holds no recording.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such recording")
    entities, store, has_footer = _load(path)
    rows = {
        e: c.rows or max((len(v) for v in c.static.values()), default=0)
        for e, c in sorted(entities.items())
    }
    return RecordedFlight(
        application_id=store.application_id,
        recording_id=store.recording_id,
        has_footer=has_footer,
        entity_paths=tuple(sorted(entities)),
        rows=rows,
        **_planned(entities),
        **_flown(entities),
        **_scene(entities),
    )


def viewer_command(path: str | Path | None = None) -> list[str]:
    """The command that opens the Rerun viewer shipped with rerun-sdk.

    Args:
        path: a ``.rrd`` to open, or None for an empty viewer that listens
            on `DEFAULT_VIEWER_URL` (for ``--viewer``).

    Returns:
        argv for `subprocess`: the ``rerun`` binary itself (so that its pid
        is the viewer's), then ``path``.
    """
    return [*_rerun_cli(), *([] if path is None else [str(path)])]


def _rerun_cli() -> list[str]:
    """The ``rerun`` binary of rerun-sdk (no Python shim), else ``python -m``."""
    spec = importlib.util.find_spec("rerun_cli")
    for folder in [] if spec is None else spec.submodule_search_locations or []:
        binary = Path(folder) / "rerun"
        if binary.is_file() and os.access(binary, os.X_OK):
            return [str(binary)]
    return [sys.executable, "-m", "rerun"]


def verify_recording(path: str | Path, timeout_s: float = 60.0) -> tuple[bool, str]:
    """Run ``rerun rrd verify`` (the CLI that ships with rerun-sdk) on a file.

    Args:
        path: the ``.rrd`` file.
        timeout_s: wall-time limit, s.

    Returns:
        (passed, the CLI's output).
    """
    done = subprocess.run(
        [*viewer_command(), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    return done.returncode == 0, (done.stdout + done.stderr).strip()


# ---- swarm recordings -------------------------------------------------------------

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
    centers, half = _boxes(lower, upper)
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
                indexes=[_time_column(time_ns(t))],
                columns=rr.Points3D.columns(
                    positions=flown, radii=np.full(len(t), 0.046),
                    colors=np.tile(color, (len(t), 1)),
                ),
            )  # fmt: skip
    t, dmin = paths.separation
    if len(t):
        rec.send_columns("/series/separation/flown", indexes=[_time_column(time_ns(t))],
                         columns=rr.Scalars.columns(scalars=dmin))  # fmt: skip
        ends = time_ns(np.array([t[0], t[-1]]))
        rec.send_columns("/series/separation/required", indexes=[_time_column(ends)],
                         columns=rr.Scalars.columns(
                             scalars=np.full(2, required_separation_m)))  # fmt: skip
    rec.log("/metadata/outcome", rr.TextDocument(to_json(summary)), static=True)
    rec.flush()
    rec.disconnect()
    return path


def recording_entity_paths(path: str | Path) -> tuple[str, ...]:
    """Every entity path of a recording file (any layout), sorted."""
    entities, _, _ = _load(Path(path))
    return tuple(sorted(entities))
