"""Flight recordings: content, timestamps, metadata, and surviving kills."""

from __future__ import annotations

import ast
import math
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from ports import free_tcp_port

from offboard import load_mission, plan
from offboard.flight_plan import FlightPlan, build_flight, landing_from
from offboard.mission.file import resolve_mission
from offboard.recording import (
    FlightRecorder,
    euler_world_deg,
    read_recording,
    time_ns,
    verify_recording,
    viewer_command,
)
from protocol.frames import q_ned_frd_from_q_world_flu
from protocol.quaternion import q_from_euler_zyx

pytestmark = [
    pytest.mark.timeout(120),
    pytest.mark.filterwarnings("error::rerun.error_utils.RerunWarning"),
]

ROOT = Path(__file__).resolve().parents[2]
T0 = 1234.56789
"""Vehicle time of the flight's start in the synthetic recordings, s."""
RATE_HZ = 100.0
GROUND = np.array([-1.0, -1.0, 0.0])
METADATA = {
    "mission": "table_4_2",
    "profile": "cf1-2014",
    "planner": {"tf": 4.0, "solve_ms": 1.25, "backend": "clarabel"},
    "config": {"rate_hz": 100.0, "hold_s": 1.0},
}
SUMMARY = {"outcome": "completed", "final_error_m": 0.012, "segments": ["a", "b"]}


def tick_times(flight: FlightPlan) -> np.ndarray:
    """100 Hz over the flight, plus every mission node's exact time (vehicle s)."""
    grid = T0 + np.arange(0.0, flight.duration, 1.0 / RATE_HZ)
    mission = flight.segment("mission")
    nodes = (T0 + mission.start_t) + mission.plan.t
    t = np.concatenate([grid, nodes])
    _, first = np.unique(time_ns(t), return_index=True)  # sorted by stamp
    return t[first]


def attitude(t: float) -> tuple[np.ndarray, np.ndarray]:
    """A slowly varying (roll, pitch, yaw) in rad, and its q_ned_frd."""
    rpy = np.array([0.1 * math.sin(t), -0.05 * math.cos(t), 0.3 + 0.01 * t])
    return rpy, q_ned_frd_from_q_world_flu(q_from_euler_zyx(*rpy))


def log_ticks(rec: FlightRecorder, flight: FlightPlan, times: np.ndarray) -> dict:
    """Fake ticks: the reference plus noise; the vehicle's own every other tick."""
    rng = np.random.default_rng(5)
    keys = ("t", "est_p", "est_v", "ref_p", "ref_v", "u", "thrust", "err", "rpy")
    logged = {k: [] for k in (*keys, "veh_t", "veh_p")}
    for k, t in enumerate(times):
        ref = flight.reference(t - T0)
        est_p = ref.position + rng.normal(0.0, 0.005, 3)
        est_v = ref.velocity + rng.normal(0.0, 0.02, 3)
        rpy, q = attitude(t - T0)
        thrust, err = 0.4 + 0.01 * (k % 7), float(np.linalg.norm(ref.position - est_p))
        own = ref.position + 0.001 if k % 2 == 0 else None
        rec.log_tick(
            t,
            ref_position=ref.position,
            ref_velocity=ref.velocity,
            est_position=est_p,
            est_velocity=est_v,
            setpoint_u_world=ref.u,
            thrust_normalized=thrust,
            q_ned_frd_cmd=q,
            vehicle_position=own,
            vehicle_velocity=None if own is None else ref.velocity,
            q_ned_frd_vehicle=None if own is None else q,
            error_m=err,
        )
        values = (t, est_p, est_v, ref.position, ref.velocity, ref.u, thrust, err, rpy)
        for key, value in zip(keys, values, strict=True):
            logged[key].append(value)
        if own is not None:
            logged["veh_t"].append(t)
            logged["veh_p"].append(own)
    return {k: np.array(v) for k, v in logged.items()}


@pytest.fixture(scope="module")
def flight() -> FlightPlan:
    mission = load_mission("table_4_2")
    return build_flight(mission, plan(mission), GROUND)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, flight):
    """A whole synthetic flight written and closed, then read back."""
    path = tmp_path_factory.mktemp("rec") / "flight.rrd"
    mission = load_mission("table_4_2")
    text = resolve_mission("table_4_2").read_text()
    rec = FlightRecorder(path)
    rec.log_mission(mission, text, METADATA)
    rec.log_flight_plan(flight, T0)
    logged = log_ticks(rec, flight, tick_times(flight))
    rec.log_outcome(SUMMARY)
    rec.close()
    rec.close()  # idempotent
    return path, logged, text, read_recording(path)


def test_file_has_its_footer_and_application_id(recorded):
    *_, back = recorded
    assert back.has_footer
    assert back.application_id == "lcvx-offboard"


@pytest.mark.flight
def test_file_verifies(recorded):
    """``rerun rrd verify`` (a process) passes the file."""
    path, *_ = recorded
    ok, out = verify_recording(path)
    assert ok, out


def test_expected_entity_paths(recorded):
    back = recorded[-1]
    expected = {
        "/world/room",
        "/world/waypoints",
        "/world/plan/path",
        "/world/flown/path",
        "/world/vehicle",
        "/world/vehicle/body",
        "/world/thrust",
        "/world/reference",
        "/metadata/mission",
        "/metadata/info",
        "/metadata/outcome",
        "/metadata/segments",
        "/series/error/norm",
        "/series/thrust/commanded",
        "/series/thrust/sigma",
        "/series/thrust_normalized/commanded",
        "/flight/reference/position",
        "/flight/reference/velocity",
    }
    for q in ("position", "velocity"):
        for a in "xyz":
            expected |= {
                f"/series/{q}/{a}/{k}" for k in ("planned", "flown", "vehicle")
            }
    for a in "xyz":
        expected |= {f"/series/u/{a}/planned", f"/series/u/{a}/commanded"}
        expected.add(f"/series/error/{a}")
    for e in ("roll", "pitch", "yaw"):
        expected |= {
            f"/series/attitude/{e}/commanded",
            f"/series/attitude/{e}/measured",
        }
    missing = expected - set(back.entity_paths)
    assert not missing


def _segment_nodes(flight: FlightPlan, name: str) -> tuple[np.ndarray, object]:
    segment = flight.segment(name)
    return time_ns((T0 + segment.start_t) + segment.plan.t), segment.plan


def test_planned_equals_the_plan_at_its_nodes(recorded, flight):
    back = recorded[-1]
    assert back.planned_t_ns.dtype == np.int64
    assert np.all(np.diff(back.planned_t_ns) > 0)
    # the mission keeps every node; take-off its all but last, landing all
    for name, keep in (
        ("mission", slice(None)),
        ("takeoff", slice(None, -1)),
        ("land", slice(None)),
    ):
        ns, p = _segment_nodes(flight, name)
        at = np.searchsorted(back.planned_t_ns, ns[keep])
        assert np.array_equal(back.planned_t_ns[at], ns[keep]), name
        np.testing.assert_allclose(
            back.planned_position[at], p.position[keep], rtol=0, atol=1e-9
        )
        np.testing.assert_allclose(
            back.planned_velocity[at], p.velocity[keep], rtol=0, atol=1e-9
        )
        u_at = np.searchsorted(back.planned_u_t_ns, ns[:-1])
        np.testing.assert_allclose(back.planned_u[u_at], p.accel, rtol=0, atol=1e-9)
        np.testing.assert_allclose(back.planned_sigma[u_at], p.sigma, rtol=0, atol=1e-9)


def test_row_counts_match_what_was_logged(recorded, flight):
    back, logged = recorded[-1], recorded[1]
    n, n_vehicle = len(logged["t"]), len(logged["veh_t"])
    planned = [s for s in flight.segments if s.plan is not None]
    nodes = sum(len(s.plan.t) for s in planned) + 2 * (
        len(flight.segments) - len(planned)
    )
    boundaries = len(flight.segments) - 1
    intervals = sum(s.plan.steps for s in planned) + len(flight.segments) - len(planned)
    rows = back.rows
    assert rows["/series/position/x/planned"] == nodes - boundaries
    assert rows["/series/u/z/planned"] == rows["/series/thrust/sigma"] == intervals
    for entity in (
        "/series/position/x/flown",
        "/series/velocity/z/flown",
        "/series/error/norm",
        "/world/vehicle",
        "/world/thrust",
        "/flight/reference/position",
        "/series/attitude/yaw/commanded",
    ):
        assert rows[entity] == n, entity
    for entity in (
        "/series/position/y/vehicle",
        "/series/velocity/x/vehicle",
        "/series/attitude/roll/measured",
    ):
        assert rows[entity] == n_vehicle, entity
    assert len(back.flown_t) == n and len(back.vehicle_t) == n_vehicle
    assert len(back.planned_t) == nodes - boundaries
    assert 1 <= rows["/world/flown/path"] <= n


def test_flown_samples_round_trip(recorded):
    back, logged = recorded[-1], recorded[1]
    assert np.array_equal(back.flown_t_ns, time_ns(logged["t"]))
    for field, key in (
        ("flown_position", "est_p"),
        ("flown_velocity", "est_v"),
        ("reference_position", "ref_p"),
        ("reference_velocity", "ref_v"),
        ("commanded_u", "u"),
        ("thrust", "thrust"),
        ("error_m", "err"),
    ):
        np.testing.assert_array_equal(getattr(back, field), logged[key], field)
    np.testing.assert_array_equal(back.vehicle_position, logged["veh_p"])
    np.testing.assert_allclose(
        back.attitude_commanded_deg, np.degrees(logged["rpy"]), atol=1e-9
    )
    assert np.array_equal(time_ns(back.vehicle_t), time_ns(logged["veh_t"]))


def test_planned_and_flown_stamps_line_up(recorded, flight):
    """A tick at exactly a node's time has the node's integer-ns stamp."""
    back = recorded[-1]
    ns, _ = _segment_nodes(flight, "mission")
    assert back.flown_t_ns.dtype == np.int64
    assert np.isin(ns, back.flown_t_ns).all()
    assert np.isin(ns, back.planned_t_ns).all()
    shared = np.intersect1d(back.flown_t_ns, back.planned_t_ns)
    assert len(shared) >= len(ns)


def test_metadata_round_trips(recorded, flight):
    _, _, text, back = recorded
    assert back.metadata == METADATA
    assert back.outcome == SUMMARY
    assert back.mission_text == text
    names = [s.name for s in back.segments]
    assert names == [s.name for s in flight.segments]
    for got, s in zip(back.segments, flight.segments, strict=True):
        assert got.start_s == pytest.approx(T0 + s.start_t, abs=1e-12)
        assert got.end_s == pytest.approx(T0 + s.end_t, abs=1e-12)


def test_scene_geometry(tmp_path):
    """Room, corridors (free bounds clipped to the room) and waypoints."""
    corridors = load_mission("table_4_3")
    path = tmp_path / "scene.rrd"
    with FlightRecorder(path) as rec:
        rec.log_mission(corridors, "", {})
    back = read_recording(path)
    np.testing.assert_allclose(back.room, [[-2.5, -2.5, 0.0], [2.5, 2.5, 3.0]])
    np.testing.assert_allclose(
        back.corridors[0], [[-2.0, -2.0, 0.0], [2.0, -0.6, 3.0]], atol=1e-6
    )
    assert back.corridors.shape == (2, 2, 3)
    assert len(back.waypoints) == 0 and len(back.flown_t) == 0
    assert back.metadata == {} and back.outcome is None


def test_a_replanned_landing_replaces_the_rest_of_the_plan(tmp_path, flight):
    mission = load_mission("table_4_2")
    cut = flight.segment("mission").start_t + 2.0
    ref = flight.reference(cut)
    landing = landing_from(mission, ref.position, ref.velocity, 0.0, cut)
    path = tmp_path / "replan.rrd"
    with FlightRecorder(path) as rec:
        rec.log_flight_plan(flight, T0)
        rec.log_flight_plan(landing, T0)
    back = read_recording(path)
    assert {"/world/plan/path_1", "/series/position/x/planned_1"} <= set(
        back.entity_paths
    )
    start = time_ns(T0 + cut)
    before = back.planned_t_ns < start
    assert back.planned_t_ns[before][-1] < start <= back.planned_t_ns[~before][0]
    ns, p = time_ns((T0 + cut) + landing.segments[0].plan.t), landing.segments[0].plan
    at = np.searchsorted(back.planned_t_ns, ns)
    np.testing.assert_allclose(back.planned_position[at], p.position, atol=1e-9)
    assert [s.name for s in back.segments] == [
        "takeoff",
        "mission",
        "land",
        "touchdown",
    ]
    assert back.segments[1].end_s == pytest.approx(T0 + cut)


def test_a_disabled_recorder_does_nothing(flight):
    rec = FlightRecorder(None)
    rec.log_flight_plan(flight, 0.0)
    rec.log_tick(
        0.0,
        ref_position=np.zeros(3),
        ref_velocity=np.zeros(3),
        est_position=np.zeros(3),
        est_velocity=np.zeros(3),
        setpoint_u_world=np.zeros(3),
        thrust_normalized=0.0,
        q_ned_frd_cmd=[1, 0, 0, 0],
        error_m=0.0,
    )
    rec.log_outcome({})
    rec.close()
    rec.close()
    assert rec.recording_id is None


def test_time_stamps_round_to_integer_ns():
    assert time_ns(2.05) == 2_050_000_000
    assert time_ns(0.1 + 0.2) == 300_000_000
    assert time_ns(np.array([1e-9, 1.5e-9])).tolist() == [1, 2]


def test_attitude_angles_are_world_flu():
    """Level, facing East (world yaw 0) is NED yaw 90 deg; read back as 0."""
    q = q_ned_frd_from_q_world_flu(q_from_euler_zyx(0.2, -0.1, 0.0))
    np.testing.assert_allclose(
        euler_world_deg(q[None]), [[np.degrees(0.2), np.degrees(-0.1), 0.0]], atol=1e-9
    )


def test_only_the_recording_package_imports_rerun():
    users = []
    for path in (ROOT / "offboard").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n.split(".")[0] == "rerun" for n in names):
                users.append(str(path.relative_to(ROOT)))
    assert users  # not vacuous: the recording package itself imports rerun
    assert all(u.startswith("offboard/recording/") for u in users), sorted(users)


def wait_for_port(port: int, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
            return
        except OSError:
            assert time.monotonic() < end, f"nothing listens on {port}"
            time.sleep(0.05)


@pytest.mark.flight
def test_streams_to_a_running_viewer_as_well(tmp_path, flight):
    """--viewer: a listening ``rerun --save`` gets the same flight as the file."""
    port, received = free_tcp_port(), tmp_path / "received.rrd"
    server = subprocess.Popen(
        [*viewer_command(), "--port", str(port), "--save", str(received)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        wait_for_port(port)
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        with FlightRecorder(tmp_path / "local.rrd", viewer_url=url) as rec:
            rec.log_mission(load_mission("table_4_2"), "", {"viewer": True})
            rec.log_flight_plan(flight, T0)
            logged = log_ticks(rec, flight, tick_times(flight)[:300])
            rec.log_outcome(SUMMARY)
        time.sleep(0.5)
    finally:
        server.terminate()
        server.wait(timeout=10)
    local, remote = read_recording(tmp_path / "local.rrd"), read_recording(received)
    assert verify_recording(tmp_path / "local.rrd")[0]
    assert np.array_equal(remote.flown_t_ns, time_ns(logged["t"]))
    np.testing.assert_array_equal(remote.flown_position, local.flown_position)
    assert np.array_equal(remote.planned_t_ns, local.planned_t_ns)
    assert remote.metadata == {"viewer": True} and remote.outcome == SUMMARY


def test_the_viewer_command_opens_a_file(tmp_path):
    argv = viewer_command(tmp_path / "f.rrd")
    assert argv[-1] == str(tmp_path / "f.rrd")
    assert Path(argv[0]).is_file()


# ---- killed writers ------------------------------------------------------------------

WRITER = textwrap.dedent(
    """
    import signal, sys, time
    import numpy as np
    from offboard import load_mission, plan

    # Ctrl-C as in a terminal, whatever the test runner's process inherited
    # (a parent may ignore or block SIGINT; both pass to a child).
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from offboard.flight_plan import build_flight
    from offboard.recording import FlightRecorder

    mission = load_mission("table_4_2")
    flight = build_flight(mission, plan(mission), np.array([-1.0, -1.0, 0.0]))
    t0 = time.time()  # vehicle time = wall epoch, so the parent can compare
    rec = FlightRecorder(sys.argv[1])
    rec.log_mission(mission, "", {"writer": "killed"})
    rec.log_flight_plan(flight, t0)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k in range(3000):  # 30 s at most
        t = t0 + k / 100.0
        time.sleep(max(0.0, t - time.time()))
        ref = flight.reference(t - t0)
        rec.log_tick(t, ref_position=ref.position, ref_velocity=ref.velocity,
                     est_position=ref.position, est_velocity=ref.velocity,
                     setpoint_u_world=ref.u, thrust_normalized=0.5,
                     q_ned_frd_cmd=q, error_m=0.0)
        if k == 10:
            print("ticking", flush=True)
    """
)


def run_and_signal(path: Path, sig: int, after_s: float) -> tuple[int, float, str]:
    """Start the writer, signal it ``after_s`` into its ticking.

    Returns:
        (exit code, epoch s when the signal was sent, the writer's stderr).
    """
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(path)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline().strip()
        if line != "ticking":
            _, err = proc.communicate(timeout=30)
            pytest.fail(f"writer did not start: {line!r} {err}")
        time.sleep(after_s)
        sent = time.time()
        os.kill(proc.pid, sig)
        _, err = proc.communicate(timeout=30)
        return proc.returncode, sent, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=10)


@pytest.mark.flight
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["TERM", "INT"])
def test_sigterm_and_ctrl_c_close_the_file_cleanly(tmp_path, sig):
    path = tmp_path / "stopped.rrd"
    rc, sent, err = run_and_signal(path, sig, 1.0)
    assert rc in (128 + sig, -sig), err
    ok, out = verify_recording(path)
    assert ok, out
    back = read_recording(path)
    assert back.has_footer and back.metadata == {"writer": "killed"}
    assert len(back.planned_t) > 100
    assert 0 <= sent - back.flown_t[-1] < 0.1  # everything up to the last tick


@pytest.mark.flight
def test_sigkill_leaves_a_readable_file_missing_under_half_a_second(tmp_path):
    path = tmp_path / "killed.rrd"
    rc, sent, _ = run_and_signal(path, signal.SIGKILL, 1.3)
    assert rc == -signal.SIGKILL
    back = read_recording(path)
    assert not back.has_footer
    assert back.metadata == {"writer": "killed"}
    assert len(back.planned_t) > 100
    lost = sent - back.flown_t[-1]
    print(f"SIGKILL: {len(back.flown_t)} ticks kept, last {1e3 * lost:.0f} ms lost")
    assert 0 <= lost < 0.5
    assert len(back.flown_t) == len(back.flown_position) > 100
    assert np.all(np.diff(back.flown_t_ns) > 0)
