"""The writer of a flight recording: `FlightRecorder`.

It writes the entities of `offboard.recording.paths` (to a file, to a
running viewer, or both) with the default blueprint of
`offboard.recording.layout.blueprint`.

Never losing data: `log_tick` only buffers (about 20 us). A background
thread sends the buffered ticks as columns (one ``send_columns`` per entity)
and flushes the stream to the file every ``flush_interval_s`` of wall time
(0.25 s; about 10 ms of work per batch at 100 Hz), so a SIGKILL loses at
most about that much: measured 21-252 ms over 16 kills at 100 Hz, and the
file still opens (`read_recording`, the viewer; ``rerun rrd optimize``
adds the missing footer). `close` sends the rest and writes the RRD
footer, so ``rerun rrd verify`` passes, then rewrites the file with its
chunks merged (about 25 times fewer) and the layout fitted to the flight
(`offboard.recording.compaction`); it also runs at interpreter exit
(after Ctrl-C, say) and on SIGTERM, which a recorder maps to
``SystemExit(143)`` while open when SIGTERM has its default disposition
(a handler installed by the caller, like the CLI's, is left alone). With
``viewer_url`` set and no viewer listening, the file is written all the
same, and `close` waits about 5 s for the viewer before giving up.
"""

from __future__ import annotations

import atexit
import threading
import warnings
from collections.abc import Mapping
from dataclasses import replace
from datetime import timedelta
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
from numpy.typing import ArrayLike

from offboard.flight_plan import FlightPlan
from offboard.mission.model import Mission
from offboard.planning import Plan
from offboard.recording.compaction import Compaction, compact_or_keep
from offboard.recording.exit_signal import map_sigterm, restore_sigterm
from offboard.recording.layout.blueprint import (
    SEGMENTS_PATH,
    SUMMARY_PATH,
    LayoutFacts,
    error_range,
    flight_blueprint,
    height_shares,
    legend_tabs,
    plot_origins,
)
from offboard.recording.layout.extent import FlightExtent
from offboard.recording.layout.plot_marks import PlotSamples, log_segment_lines
from offboard.recording.layout.summary_panel import summary_markdown
from offboard.recording.paths import (
    AXES,
    EULER,
    MISSION_TIMELINE,
    PLANNED_RGBA,
    REPLANS_PATH,
    SKY_BLUE,
    TIMELINE,
    FloatArray,
    json_document,
    planned_path,
    planned_series,
    replan_series,
    segments_document,
    sigma_series,
    time_columns,
    time_ns,
)
from offboard.recording.planned import (
    dense_path,
    join_blocks,
    segment_samples,
    segment_table,
)
from offboard.recording.scene import log_scene, log_waypoints
from offboard.recording.scene_ticks import send_scene
from offboard.recording.styles import log_airframe, log_flown_styles, log_plan_styles
from offboard.recording.ticks import (
    Tick,
    euler_world_deg,
    optional_vector,
    vector,
    xyzw_world,
)

FLUSH_TIMEOUT_S = 0.1
"""Longest wait of one flush, s (a viewer that is not running times out)."""
PLANNED_RADIUS_UI = -3.0
"""Line radius of the planned 3D path, ui points (negative: the same on
screen at any framing): a wide translucent band under the flown line."""


class FlightRecorder:
    """Writes one flight's recording; see the module docstring.

    The entities it writes are listed in `offboard.recording.paths`. With
    neither ``path`` nor ``viewer_url`` every method does nothing, so a
    caller can always hold one.
    """

    def __init__(
        self,
        path: Path | None,
        *,
        viewer_url: str | None = None,
        application_id: str = "lcvx-offboard",
        flush_interval_s: float = 0.25,
        compact: bool = True,
    ):
        """Open the sinks and start the flush thread.

        Args:
            path: the ``.rrd`` file to write (overwritten), or None.
            viewer_url: a running viewer's gRPC URL to stream to as well,
                e.g. ``rerun+http://127.0.0.1:9876/proxy``, or None.
            application_id: the recording's application id.
            flush_interval_s: wall-time period of sending and flushing, s;
                after a SIGKILL at most about this much is missing.
            compact: rewrite the file with merged chunks and the final
                layout when it closes (`offboard.recording.compaction`).
        """
        self.path = None if path is None else Path(path)
        self.flush_interval_s = float(flush_interval_s)
        self.compact = bool(compact)
        self._ticks: list[Tick] = []
        self._replans: list[tuple[float, Plan, float]] = []
        self._buffer_lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._plans = 0
        self._last_path_point: FloatArray | None = None
        self._airframe_logged = False
        self._flush_failed = False
        self._closed = False
        self._previous_sigterm: object = None
        self._extent = FlightExtent()
        self._plots = PlotSamples(plot_origins())
        self._mission: Mission | None = None
        self._room: tuple | None = None
        self._planner: Mapping[str, object] | None = None
        self._segments: list[dict[str, object]] = []
        self._mission_start_ns: int | None = None
        self.compaction: Compaction | None = None
        """Chunks and bytes before and after the compaction at close (or None)."""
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
        self._previous_sigterm = map_sigterm()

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
        self._mission, self._room = mission, log_scene(rec, mission)
        planner = metadata.get("planner")
        self._planner = planner if isinstance(planner, Mapping) else None
        rec.log("/metadata/mission", rr.TextDocument(mission_text), static=True)
        rec.log("/metadata/info", *json_document(metadata), static=True)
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
        blocks = [segment_samples(s, t0, flight.gravity) for s in flight.segments]
        ns, state = join_blocks([b[0] for b in blocks])
        u_ns, inputs = join_blocks([b[1] for b in blocks])
        with self._send_lock:
            log_plan_styles(self._rec, index)
            strips = self._log_plan_path(flight, index)
            if index == 0:
                self._first_plan_facts(flight, t0, strips)
            self._log_segments(flight, t0)
            for i, a in enumerate(AXES):
                self._scalars(planned_series("position", a, index), ns, state[:, i])
                self._scalars(planned_series("velocity", a, index), ns, state[:, 3 + i])
                self._scalars(planned_series("u", a, index), u_ns, inputs[:, i])
            self._scalars(sigma_series(index), u_ns, inputs[:, 3])
            self._segments = segment_table(flight, t0)
            self._rec.log(
                segments_document(index),
                *json_document({"segments": self._segments}),
                static=True,
            )
            self._flush()

    def _log_plan_path(self, flight: FlightPlan, index: int) -> list[FloatArray]:
        """The static 3D path, one strip per segment (unlabelled: see the lane)."""
        strips = [dense_path(s) for s in flight.segments]
        self._rec.log(
            planned_path(index),
            rr.LineStrips3D(
                strips,
                colors=[PLANNED_RGBA if index == 0 else (*SKY_BLUE, 170)],
                radii=PLANNED_RADIUS_UI,
            ),
            static=True,
        )
        return strips

    def _log_segments(self, flight: FlightPlan, t0: float) -> None:
        """The segments lane: each segment's name from its start; "landed" after."""
        names = [s.name for s in flight.segments] + ["landed"]
        starts = [t0 + s.start_t for s in flight.segments] + [t0 + flight.duration]
        self._rec.send_columns(
            SEGMENTS_PATH,
            indexes=self._index(time_ns(starts)),
            columns=rr.StateChange.columns(state=names),
        )

    def _first_plan_facts(self, flight: FlightPlan, t0: float, strips: list) -> None:
        """Waypoints on the vehicle clock; the live layout framed on the plan."""
        mission = flight.segment("mission")
        span = None
        if mission is not None:
            span = (
                int(time_ns(t0 + mission.start_t)),
                int(time_ns(t0 + mission.end_t)),
            )
            self._mission_start_ns = span[0]
            if self._mission is not None and self._room is not None:
                log_waypoints(
                    self._rec, self._mission, self._room, t0 + mission.start_t
                )
        self._extent.add_plan(strips, span)
        self._rec.send_blueprint(flight_blueprint(self._extent.facts(live=True)))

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
        tick = Tick(
            int(time_ns(t)),
            vector(ref_position),
            vector(ref_velocity),
            vector(est_position),
            vector(est_velocity),
            vector(setpoint_u_world),
            float(thrust_normalized),
            vector(q_ned_frd_cmd, 4),
            optional_vector(vehicle_position),
            optional_vector(vehicle_velocity),
            optional_vector(q_ned_frd_vehicle, 4),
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
        ns = int(time_ns(t))
        self._rec.set_time(TIMELINE, duration=np.timedelta64(ns, "ns"))
        if self._mission_start_ns is not None:
            mission_ns = np.timedelta64(ns - self._mission_start_ns, "ns")
            self._rec.set_time(MISSION_TIMELINE, duration=mission_ns)
        self._rec.log(
            REPLANS_PATH,
            rr.LineStrips3D(
                [plan.position], colors=[SKY_BLUE], radii=PLANNED_RADIUS_UI
            ),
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
        self._rec.log("/metadata/outcome", *json_document(summary), static=True)
        name = self._mission.name if self._mission is not None else "flight"
        text = summary_markdown(name, summary, self._planner, self._segments)
        self._rec.log(
            SUMMARY_PATH, rr.TextDocument(text, media_type="text/markdown"), static=True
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
            self._log_segment_lines()
        finally:
            self._rec.disconnect()  # writes the footer
            atexit.unregister(self.close)
            restore_sigterm(self._previous_sigterm)
            self._previous_sigterm = None
        if self.path is not None and self.compact:
            final = flight_blueprint(self._final_facts())
            self.compaction = compact_or_keep(self.path, final)

    def _fixed_ranges(self) -> dict[str, tuple[float, float]]:
        """Plots with a fixed value range: the error plot's, once known."""
        span = error_range(self._extent.mission_error_max())
        return {} if span is None else {"/series/error": span}

    def _log_segment_lines(self) -> None:
        """Each plot's dotted lines at the segments' starts and the landing."""
        starts = [s["start_s"] for s in self._segments[1:]]
        if self._segments:
            starts.append(self._segments[-1]["end_s"])
        with self._send_lock:
            log_segment_lines(
                self._rec,
                self._plots,
                [int(time_ns(t)) for t in starts],
                self._fixed_ranges(),
                self._index,
            )
            self._flush()

    def _final_facts(self) -> LayoutFacts:
        """The closed file's layout facts, legends placed off the data."""
        legends = self._plots.legend_corners(
            legend_tabs(), self._fixed_ranges(), height_shares()
        )
        return replace(self._extent.facts(live=False), legends=legends)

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

    def _index(self, ns: np.ndarray) -> list[rr.TimeColumn]:
        """Index columns of vehicle stamps ``ns``: vehicle and mission time."""
        return time_columns(ns, self._mission_start_ns)

    def _scalars(self, entity: str, ns: np.ndarray, values: np.ndarray) -> None:
        """One column of scalars (n,) or (n, k) at stamps ``ns``."""
        self._plots.add(entity, ns, values)
        self._rec.send_columns(
            entity,
            indexes=self._index(ns),
            columns=rr.Scalars.columns(scalars=values),
        )

    def _send_ticks(self, ticks: list[Tick]) -> None:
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
        error_m = np.array([k.error_m for k in ticks])
        if not self._airframe_logged:  # drawn once there is a pose for it
            log_airframe(self._rec)
            self._airframe_logged = True
        self._extent.add_ticks(ns, est_p, error_m)
        self._scalars("/series/error/norm", ns, error_m)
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
        self._last_path_point = send_scene(
            self._rec, self._index, ns, est_p, ref_p, u, self._last_path_point
        )

    def _send_attitude(self, kind: str, ns: np.ndarray, q: np.ndarray) -> None:
        """Roll, pitch and yaw series (deg) of attitudes ``q`` (n, 4) NED/FRD."""
        angles = euler_world_deg(q)
        for i, e in enumerate(EULER):
            self._scalars(f"/series/attitude/{e}/{kind}", ns, angles[:, i])

    def _send_vehicle(
        self, ticks: list[Tick], ns: np.ndarray, est_p: np.ndarray, q_cmd: np.ndarray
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
            indexes=self._index(ns),
            columns=rr.Transform3D.columns(translation=where, quaternion=xyzw_world(q)),
        )

    def _log_styles(self) -> None:
        """Names, colours and widths of the flown series (static)."""
        log_flown_styles(self._rec)
