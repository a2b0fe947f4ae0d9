"""The closed file's marks: mission time, segment lines, legends, rounded metadata."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader
from synthetic_flight import table_4_2_flight, write_synthetic_flight

from offboard import load_mission
from offboard.recording import read_recording, time_ns
from offboard.recording.layout.blueprint import error_range, plot_origins
from offboard.recording.layout.plot_marks import (
    BOUNDARY_ENTITY,
    BOUNDARY_POINTS,
    PlotSamples,
)
from offboard.recording.paths import MISSION_TIMELINE, TIMELINE, round_number

pytestmark = [
    pytest.mark.timeout(120),
    pytest.mark.filterwarnings("error::rerun.error_utils.RerunWarning"),
]

T0 = 321.123456789
SUMMARY = {
    "outcome": "completed",
    "tracking_rms_m": 0.014267654183445454,
    "flight_time_s": 18.998550985409477,
    "loop": {"rate_hz": 97.00914901577409, "ticks": 2045},
    "gap": 1.8029631121407874e-09,
}


@pytest.fixture(scope="module")
def closed(tmp_path_factory):
    """A synthetic table_4_2 flight (the reference plus a wobble), closed."""
    flight = table_4_2_flight()
    path = tmp_path_factory.mktemp("marks") / "flight.rrd"
    write_synthetic_flight(path, flight, T0, SUMMARY,
                           {"planner": {"total_ms": 5.123456}},
                           flush_interval_s=3600.0)  # fmt: skip
    return flight, path


def _temporal(path, entity: str) -> dict[str, np.ndarray]:
    """Every temporal row of one entity: index columns as int ns, and scalars."""
    reader = RrdReader(path)
    cols: dict[str, list] = {}
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        for name in (TIMELINE, MISSION_TIMELINE):
            if name in batch.schema.names:
                cols.setdefault(name, []).append(
                    batch.column(name).cast(pa.int64()).to_numpy()
                )
        rows = batch.column("Scalars:scalars").to_pylist()
        cols.setdefault("value", []).append(np.array([v[0] for v in rows]))
        cols.setdefault("all", []).append(np.array([x for v in rows for x in v]))
    return {k: np.concatenate(v) for k, v in cols.items()}


def test_mission_time_is_vehicle_time_from_the_mission_start(closed):
    flight, path = closed
    start_ns = time_ns(T0 + flight.segment("mission").start_t)
    flown = _temporal(path, "/series/position/x/flown")
    np.testing.assert_array_equal(flown[MISSION_TIMELINE], flown[TIMELINE] - start_ns)
    # the mission file's waypoint time is read on mission_time: the plan is
    # at the waypoint there (the planner's own constraint)
    wp = load_mission("table_4_2").waypoints[0]
    at = []
    for a in "xyz":
        planned = _temporal(path, f"/series/position/{a}/planned")
        hit = planned[MISSION_TIMELINE] == time_ns(wp.time)
        assert np.count_nonzero(hit) == 1
        at.append(planned["value"][hit][0])
    np.testing.assert_allclose(at, wp.position, atol=1e-6)


def test_every_plot_has_dotted_lines_at_the_segment_starts(closed):
    flight, path = closed
    starts = [T0 + s.start_t for s in flight.segments[1:]] + [T0 + flight.duration]
    back = read_recording(path)
    error = error_range(
        float(
            back.error_m[
                (back.flown_t >= T0 + flight.segment("mission").start_t)
                & (back.flown_t <= T0 + flight.segment("mission").end_t)
            ].max()
        )
    )
    for origin in plot_origins():
        lines = _temporal(path, f"{origin}/{BOUNDARY_ENTITY}")
        stamps, counts = np.unique(lines[TIMELINE], return_counts=True)
        np.testing.assert_array_equal(stamps, time_ns(np.array(starts)), err_msg=origin)
        assert np.all(counts == BOUNDARY_POINTS)
        lo, hi = lines["value"].min(), lines["value"].max()
        if origin == "/series/error":
            np.testing.assert_allclose((lo, hi), error, rtol=1e-9)
            continue
        data = [
            _temporal(path, e).get("all", np.zeros(0))
            for e in (origin, *back.entity_paths)
            if (e == origin or e.startswith(origin + "/"))
            and not e.endswith(BOUNDARY_ENTITY)
        ]
        assert data, origin
        everything = np.concatenate(data)
        assert (lo, hi) == (everything.min(), everything.max()), origin


def test_legend_goes_to_the_corner_the_data_leaves_empty():
    plots = PlotSamples(["/a", "/b"])
    ns = np.arange(0, 10_000_000_000, 10_000_000)
    rising = np.linspace(0.0, 1.0, len(ns))  # empty top left and bottom right
    plots.add("/a/s", ns, rising)
    plots.add("/b/s", ns, 1.0 - rising)  # empty bottom left and top right
    heights = {"/a": 1 / 3, "/b": 1 / 3, "/c": 1 / 3, "/d": 1 / 3}
    assert plots.legend_corners([(["/a"], False), (["/b"], False)], {}, heights) == {
        "/a": "LeftTop",
        "/b": "RightTop",
    }
    # high on the left, both high and low on the right: only bottom left empty
    mixed = (np.arange(len(ns)) % 3 == 0).astype(float)
    high_first = np.where(ns < 5_000_000_000, 1.0, mixed)
    plots = PlotSamples(["/c", "/d"])
    plots.add("/c/s", ns, high_first)
    plots.add("/d/s", ns, np.full(len(ns), 0.5) + 0.5 * np.sin(ns / 1e8))
    assert plots.legend_corners([(["/c", "/d"], True)], {}, heights) == {
        "/c": "LeftBottom"
    }


def _text(path, entity: str) -> str:
    reader = RrdReader(path)
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.entity_path == entity and chunk.is_static:
            batch = chunk.to_record_batch()
            if "TextDocument:text" in batch.schema.names:
                return batch.column("TextDocument:text").to_pylist()[0][0]
    raise AssertionError(f"no text at {entity}")


def test_metadata_is_shown_rounded_and_read_back_exact(closed):
    _, path = closed
    shown = json.loads(_text(path, "/metadata/outcome"))
    assert shown["tracking_rms_m"] == 0.01427
    assert shown["flight_time_s"] == 18.999  # never coarser than a ms
    assert shown["loop"] == {"rate_hz": 97.009, "ticks": 2045}
    assert shown["gap"] == 1.803e-09
    segments = json.loads(_text(path, "/metadata/segments"))["segments"]
    assert all(round_number(s["start_s"]) == s["start_s"] for s in segments)
    back = read_recording(path)
    assert back.outcome == SUMMARY  # the exact copy beside the text
    assert back.metadata == {"planner": {"total_ms": 5.123456}}
    assert back.segments[0].start_s == pytest.approx(T0, abs=1e-12)


@pytest.mark.parametrize(
    ("x", "rounded"),
    [(0.0142676, 0.01427), (1234.56789, 1234.568), (-2.5e-7, -2.5e-7), (0.0, 0.0)],
)
def test_round_number(x, rounded):
    assert round_number(x) == rounded
