"""The default layout (blueprint), the summary panel and compaction at close."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import rerun.blueprint as rrb
from rerun.chunk import RrdReader
from synthetic_flight import table_4_2_flight, write_synthetic_flight

from offboard import load_mission
from offboard.mission.file import resolve_mission
from offboard.recording import FlightRecorder, read_recording, time_ns
from offboard.recording.compaction import compact_recording, temporary_path
from offboard.recording.layout.blueprint import (
    SEGMENTS_PATH,
    SUMMARY_PATH,
    LayoutFacts,
    flight_blueprint,
)
from offboard.recording.layout.framing import (
    ASPECT,
    ELEVATION_RAD,
    FIELD_OF_VIEW_RAD,
    FILL,
    fit_camera,
)
from offboard.recording.layout.summary_panel import summary_markdown
from offboard.recording.swarm import closest_pair, swarm_blueprint
from offboard.swarm.separation import SwarmPaths

pytestmark = [
    pytest.mark.timeout(120),
    pytest.mark.filterwarnings("error::rerun.error_utils.RerunWarning"),
]

T0 = 100.0
PLANNER = {
    "total_ms": 6.4,
    "lossless_gap": 1.8e-9,
    "backend": "clarabel",
    "status": "optimal",
}
SUMMARY = {
    "outcome": "completed",
    "reason": "",
    "tracking_rms_m": 0.01374,
    "tracking_max_m": 0.02271,
    "fuel_planned": 39.4753,
    "fuel_used": 39.41,
    "flight_time_s": 18.97,
    "final_error_m": 0.0124,
}


def _views(container) -> list:
    """Every view under a blueprint container, depth first."""
    found = []
    for part in container.contents:
        found += (
            _views(part)
            if hasattr(part, "contents") and not hasattr(part, "origin")
            else [part]
        )
    return found


def _first(batch) -> list:
    return batch.as_arrow_array().to_pylist()[0]


def _projected(points, position, target):
    """Points seen from an eye at ``position`` looking at ``target`` (z up).

    Tangents (x right, y up) of the angle off the line of sight, through a
    look-at matrix built here, independently of `fit_camera`.
    """
    forward = (target - position) / np.linalg.norm(target - position)
    side = np.cross(forward, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    look = np.stack([side, np.cross(side, forward), forward])
    cam = (points - position) @ look.T
    assert np.all(cam[:, 2] > 0)  # everything in front of the eye
    return cam[:, 0] / cam[:, 2], cam[:, 1] / cam[:, 2]


@pytest.mark.parametrize("seed", range(6))
def test_camera_fits_the_points_in_the_view_and_fills_it(seed):
    rng = np.random.default_rng(seed)
    scale = rng.uniform(0.3, 6.0, 3)
    points = rng.normal(size=(300, 3)) * scale + rng.uniform(-5, 5, 3)
    camera = fit_camera(points)
    x, y = _projected(points, camera.position, camera.target)
    half_y = math.tan(FIELD_OF_VIEW_RAD / 2)
    half_x = ASPECT * half_y
    assert np.all(np.abs(x) <= FILL * half_x + 1e-9)
    assert np.all(np.abs(y) <= FILL * half_y + 1e-9)
    # centred (within 2 % of the view), the tighter direction filled to FILL
    assert abs(x.max() + x.min()) / 2 < 0.02 * half_x
    assert abs(y.max() + y.min()) / 2 < 0.02 * half_y
    fill = max(np.ptp(x) / (2 * half_x), np.ptp(y) / (2 * half_y))
    assert fill == pytest.approx(FILL, abs=0.02)
    assert camera.position[2] > camera.target[2]  # from above
    assert camera.position[1] < camera.target[1]  # from the south: x to the right


def test_camera_looks_across_a_diagonal_path_not_along_it():
    """Seen from the south-west (along its line) the path is a short stroke."""
    s = np.linspace(0.0, 1.0, 50)[:, None]
    path = np.array([-1.0, -1.0, 1.0]) + s * np.array([2.0, 2.0, 1.0])
    camera = fit_camera(path)
    half_y = math.tan(FIELD_OF_VIEW_RAD / 2)
    x, y = _projected(path, camera.position, camera.target)
    chosen = np.ptp(x) / (2 * ASPECT * half_y) * np.ptp(y) / (2 * half_y)
    along_line = np.array([-1.0, -1.0, 2 * math.tan(ELEVATION_RAD) * math.sqrt(0.5)])
    eye = camera.target + np.linalg.norm(camera.position - camera.target) * along_line
    x, y = _projected(path, eye, camera.target)
    edge_on = np.ptp(x) / (2 * ASPECT * half_y) * np.ptp(y) / (2 * half_y)
    assert chosen > 3 * edge_on
    assert chosen == pytest.approx(np.prod(camera.fill), rel=1e-6)


def test_blueprint_views_cover_every_recorded_group():
    box = np.array([[0.0, 0, 0], [1, 1, 1]])
    facts = LayoutFacts(box, (int(5e9), int(9e9)), 0.02, live=False)
    views = _views(flight_blueprint(facts).root_container)
    origins = {str(v.origin) for v in views}
    for origin in (
        "/world",
        SUMMARY_PATH,
        SEGMENTS_PATH,
        "/series/error",
        "/flight/reference/position",
        "/series/thrust",
        "/metadata/segments",
        "/metadata/outcome",
        "/metadata/info",
        "/metadata/mission",
    ):
        assert origin in origins, origin
    for q in ("position", "velocity", "u"):
        assert {f"/series/{q}/{a}" for a in "xyz"} <= origins
    plots = [v for v in views if v.class_identifier == "TimeSeries"]
    assert all("(" in v.name and ")" in v.name for v in plots)  # a unit on every axis
    lanes = [v for v in views if str(v.origin) == SEGMENTS_PATH]
    assert len(lanes) == 5  # above the plots of every tab of plots


def test_blueprint_frames_scales_and_opens_on_the_mission():
    framed = np.array([[-1.0, -1.2, 0.0], [0.3, 0.0, 1.5], [1.0, 1.0, 2.1]])
    facts = LayoutFacts(framed, (int(7e9), int(11e9)), 0.0227, live=False)
    bp = flight_blueprint(facts)
    views = _views(bp.root_container)
    scene = next(v for v in views if v.class_identifier == "3D")
    eye = scene.properties["EyeControls3D"]
    camera = fit_camera(framed)
    np.testing.assert_allclose(_first(eye.position), camera.position, rtol=1e-6)
    np.testing.assert_allclose(_first(eye.look_target), camera.target, rtol=1e-6)
    error = next(v for v in views if str(v.origin) == "/series/error")
    lo, hi = _first(error.properties["ScalarAxis"].range)
    assert lo == -hi and 1.25 * 0.0227 <= hi < 4 * 1.25 * 0.0227
    mantissa = hi / 10 ** math.floor(math.log10(hi))
    assert min(abs(mantissa - k) for k in (1, 2, 3, 4, 5, 6)) < 1e-9
    panel = bp.time_panel
    assert (panel.timeline, panel.play_state, panel.loop_mode) == (
        "time",
        "playing",
        "selection",
    )
    sel = panel.time_selection
    assert (sel.min.value, sel.max.value) == (int(7e9), int(11e9))
    live = flight_blueprint(LayoutFacts()).time_panel
    assert live.play_state == "following" and live.time_selection is None


def test_summary_panel_rounds_and_names_units():
    text = summary_markdown("table_4_2", SUMMARY, PLANNER)
    for part in (
        "table_4_2: completed",
        "RMS 13.7 mm",
        "max 22.7 mm",
        "fuel planned 39.5 m/s",
        "used 39.4 m/s",
        "planner 6 ms",
        "losslessness gap 1.8e-09 m/s^2",
        "flight 19.0 s",
    ):
        assert part in text, part
    empty = summary_markdown(
        "m", {"outcome": "aborted", "tracking_rms_m": math.nan}, None
    )
    assert "RMS - mm" in empty and "planner - ms" in empty


def test_closest_pair_is_where_the_summary_says():
    t = np.linspace(0.0, 4.0, 41)
    a = np.stack([t, np.zeros_like(t), np.ones_like(t)], axis=1)
    b = np.stack([t, 2.0 - t / 2, np.ones_like(t)], axis=1)
    paths = SwarmPaths(
        ("a", "b"),
        {"a": (t, a), "b": (t, b)},
        {"a": (t, a), "b": (t, b)},
        (t, np.linalg.norm(a - b, axis=1)),
    )
    summary = {
        "separation": {"mission": {"pair": ["a", "b"], "at_s": 2.05, "min_m": 0.975}}
    }
    closest = closest_pair(paths, summary)
    np.testing.assert_allclose(closest["positions"], [[2.05, 0, 1], [2.05, 0.975, 1]])
    assert closest_pair(paths, {"separation": {"mission": {"pair": None}}}) is None
    bp = swarm_blueprint(paths, (np.full(3, -3.0), np.full(3, 3.0)))
    assert isinstance(bp, rrb.Blueprint)
    assert bp.time_panel.timeline == "mission_time"  # the swarm's common clock
    origins = {str(v.origin) for v in _views(bp.root_container)}
    assert {"/", "/series/separation", "/metadata/summary"} <= origins


# ---- a synthetic flight, recorded with and without compaction ---------------------


def _record(path, flight, compact: bool) -> FlightRecorder:
    """Batches only where the loop drains (not on the flush thread's wall clock)."""
    return write_synthetic_flight(
        path, flight, T0, SUMMARY, {"planner": PLANNER},
        mission_text=resolve_mission("table_4_2").read_text(),
        wobble=lambda k: np.full(3, 0.002 * np.sin(k)),
        compact=compact, flush_interval_s=3600.0,
    )  # fmt: skip


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    flight = table_4_2_flight()
    folder = tmp_path_factory.mktemp("layout")
    loose = _record(folder / "loose.rrd", flight, compact=False)
    packed = _record(folder / "packed.rrd", flight, compact=True)
    return flight, loose, packed


def _chunks(path) -> int:
    reader = RrdReader(path)
    return sum(1 for _ in reader.stream(store=reader.recordings()[0]))


def test_compaction_merges_chunks_and_keeps_every_row(flights):
    _, loose, packed = flights
    assert loose.compaction is None and packed.compaction is not None
    c = packed.compaction
    assert (
        c.chunks_after == _chunks(packed.path)
        and c.bytes_after == packed.path.stat().st_size
    )
    assert c.chunks_before >= 5 * c.chunks_after
    assert _chunks(loose.path) >= 5 * _chunks(packed.path)
    a, b = read_recording(loose.path), read_recording(packed.path)
    assert b.has_footer and a.entity_paths == b.entity_paths and a.rows == b.rows
    for name in (
        "flown_t_ns",
        "flown_position",
        "planned_t_ns",
        "planned_position",
        "error_m",
        "commanded_u",
        "waypoints",
        "room",
    ):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert not temporary_path(packed.path).exists()


def test_compacting_again_changes_nothing_but_the_layout(flights, tmp_path):
    _, loose, _ = flights
    copy = tmp_path / "copy.rrd"
    shutil.copy(loose.path, copy)
    before = read_recording(copy)
    done = compact_recording(copy, flight_blueprint(LayoutFacts(live=False)))
    after = read_recording(copy)
    assert done.chunks_after < done.chunks_before
    assert after.recording_id == before.recording_id
    assert after.application_id == before.application_id == "lcvx-offboard"
    assert after.rows == before.rows
    assert len(RrdReader(copy).blueprints()) == 1


def test_closed_file_has_the_flown_layout_and_vehicle_clock_labels(flights):
    flight, _, packed = flights
    mission = flight.segment("mission")
    reader = RrdReader(packed.path)
    assert len(reader.blueprints()) == 1  # only the final layout
    labels = []
    for chunk in reader.stream(store=reader.recordings()[0]):
        if chunk.entity_path == "/world/waypoints" and chunk.is_static:
            labels = chunk.to_record_batch().column("Points3D:labels").to_pylist()[0]
    wp = load_mission("table_4_2").waypoints[0]
    vehicle = T0 + mission.start_t + wp.time
    assert labels == [f"{wp.name}, t = {vehicle:.2f} s (mission_time {wp.time:g} s)"]


def test_segments_lane_and_summary_are_recorded(flights):
    flight, _, packed = flights
    reader = RrdReader(packed.path)
    states, stamps, summary = [], [], ""
    for chunk in reader.stream(store=reader.recordings()[0]):
        batch = chunk.to_record_batch()
        if chunk.entity_path == SEGMENTS_PATH:
            states += [s[0] for s in batch.column("StateChange:state").to_pylist()]
            stamps += batch.column("time").cast("int64").to_pylist()
        if chunk.entity_path == SUMMARY_PATH:
            summary = batch.column("TextDocument:text").to_pylist()[0][0]
    names = [s.name for s in flight.segments] + ["landed"]
    starts = [T0 + s.start_t for s in flight.segments] + [T0 + flight.duration]
    order = np.argsort(stamps)
    assert [states[i] for i in order] == names
    np.testing.assert_array_equal(np.array(stamps)[order], time_ns(np.array(starts)))
    assert "RMS 13.7 mm" in summary and "gap 1.8e-09" in summary
    m = flight.segment("mission")
    window = f"mission {T0 + m.start_t:.2f}-{T0 + m.end_t:.2f}"
    assert f"segments (vehicle s): takeoff {T0:.2f}-" in summary and window in summary
