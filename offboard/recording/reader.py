"""Reading a flight recording back: `read_recording` -> `RecordedFlight`.

Reads the entities of `offboard.recording.paths` into numpy arrays with
rerun's chunk reader, which also opens files whose writer was killed (no
footer). A plan logged again (suffix ``_1``, ``_2``, ...) replaces the
earlier ones from its first sample on. World frame, SI units, times in
vehicle s (and the exact integer ns stamps).
"""

from __future__ import annotations

import dataclasses
import json
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr

from offboard.recording.paths import (
    AXES,
    EULER,
    EXACT_JSON,
    TIMELINE,
    FloatArray,
    planned_path,
    planned_series,
    segments_document,
    sigma_series,
)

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
        for n in (n for n in names if not n.startswith("rerun.")):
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


def _json(entities: Mapping[str, _Entity], entity: str) -> object | None:
    """A JSON document at full precision (`EXACT_JSON`, else its text), or None."""
    cols = entities.get(entity)
    rows = None if cols is None else cols.static.get(EXACT_JSON)
    text = rows[-1][0] if rows and rows[-1] else _text(entities, entity)
    return None if text is None else json.loads(text)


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
        doc = _json(entities, segments_document(k))
        table = [] if not isinstance(doc, dict) else doc["segments"]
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
    info = _json(entities, "/metadata/info")
    outcome = _json(entities, "/metadata/outcome")
    return {
        "planned_path": tuple(np.array(s, float).reshape(-1, 3) for s in strips),
        "room": room[0] if len(room) else np.zeros((0, 3)),
        "corridors": _corners(entities, "/world/corridors"),
        "waypoints": np.array(waypoints, float).reshape(-1, 3),
        "mission_text": _text(entities, "/metadata/mission") or "",
        "metadata": info if isinstance(info, dict) else {},
        "outcome": outcome if isinstance(outcome, dict) else None,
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


def recording_entity_paths(path: str | Path) -> tuple[str, ...]:
    """Every entity path of a recording file (any layout), sorted."""
    entities, _, _ = _load(Path(path))
    return tuple(sorted(entities))
