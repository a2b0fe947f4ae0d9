"""The one-command demo, and recordings of real flights that are cut short."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from crtp_harness import setpoint_rate_hz
from ports import free_udp_port

import offboard
from offboard.demo import run_demo
from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.link import LinkKind
from offboard.recording import read_recording, verify_recording
from offboard.vehicle.file import load_vehicle
from protocol.crtp.packet_log import read_packet_log

pytestmark = [pytest.mark.flight, pytest.mark.timeout(180)]


def test_demo_end_to_end(tmp_path):
    """Files exist, the recording verifies, plan and flight read back right."""
    outcome, files = run_demo(tmp_path, "table_4_2", speed=2.0, progress=lambda _: None)
    assert outcome.value == "completed"
    for name in ("flight.rrd", "flight.tlog", "summary.txt", "summary.json"):
        assert (tmp_path / name).stat().st_size > 0
    figures = sorted((tmp_path / "figures").glob("*.png"))
    assert len(figures) >= 4 and all(f in files for f in figures)
    ok, text = verify_recording(tmp_path / "flight.rrd")
    assert ok, text
    rec = read_recording(tmp_path / "flight.rrd")
    mission = offboard.load_mission("table_4_2")
    c = FlyConfig(mission="table_4_2")  # the demo flies the runner's defaults
    margins = c.margins(load_vehicle(c.profile))  # on the demo's vehicle
    flown_plan = offboard.plan(margins.apply(mission))
    mission_seg = next(s for s in rec.segments if s.name == "mission")
    in_mission = (rec.planned_t >= mission_seg.start_s - 1e-9) & (
        rec.planned_t <= mission_seg.end_s + 1e-9
    )
    np.testing.assert_allclose(rec.planned_position[in_mission], flown_plan.position,
                               atol=1e-6)  # fmt: skip
    hold = next(s for s in rec.segments if s.name == "hold")
    at_end = np.flatnonzero(rec.flown_t <= hold.end_s)[-1]
    assert np.linalg.norm(rec.flown_position[at_end] - mission.final_position) < 0.05
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["outcome"] == "completed"
    assert rec.outcome is not None and rec.outcome["outcome"] == "completed"


def test_demo_over_crtp(tmp_path):
    """``offboard demo --link crtp``: Table 4.2 through cflib, the MAVLink bounds.

    The emulator speaks CRTP only; the demo writes a CRTP packet log in
    place of the tlog, every other file as over MAVLink.
    """
    outcome, files = run_demo(tmp_path, "table_4_2", speed=2.0,
                              progress=lambda _: None, link=LinkKind.CRTP)  # fmt: skip
    assert outcome.value == "completed"
    assert not (tmp_path / "flight.tlog").exists()
    assert tmp_path / "flight.crtplog" in files
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["link"] == "crtp" and summary["position_source"] == "vehicle"
    assert summary["tracking_rms_m"] < 0.03 and summary["tracking_max_m"] < 0.06
    assert summary["final_error_m"] < 0.05
    sent, rate, _ = setpoint_rate_hz(read_packet_log(tmp_path / "flight.crtplog"))
    # 100 Hz, within 15 %: a 3 ms stall of a loaded 2-core machine costs a tick
    assert rate == pytest.approx(100, rel=0.15) and sent > 1000
    assert verify_recording(tmp_path / "flight.rrd")[0]
    assert len(list((tmp_path / "figures").glob("*.png"))) >= 4


def _fly_process(tmp_path, port: int) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "offboard", "fly", "table_4_2",
           "--connect", f"udpin:127.0.0.1:{port}", "--record",
           str(tmp_path / "f.rrd"), "--json"]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip


def _sitl(port: int) -> subprocess.Popen:
    return start_sitl([f"udpout:127.0.0.1:{port}"], [(-1.0, -1.0, 0.0)],
                      stdout=None, profile=DEMO_PROFILE, speed=2.0,
                      seed=None)  # fmt: skip


def _wait_into_the_mission(
    path, fly: subprocess.Popen, timeout_s: float = 90.0
) -> None:
    """Until the recording being written has flown 1 s into the mission segment.

    Polled, not slept: a slow machine takes longer to connect and take off
    (CI once had 72 flown samples after a fixed 6 s).
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert fly.poll() is None, fly.communicate()[1][-2000:]
        try:
            rec = read_recording(path)
        except Exception:  # noqa: BLE001 - not written yet, or mid-write: look again
            rec = None
        mission = [s for s in rec.segments if s.name == "mission"] if rec else []
        if mission and len(rec.flown_t) and rec.flown_t[-1] > mission[0].start_s + 1.0:
            return
        time.sleep(0.5)
    raise AssertionError(f"{path}: not into the mission within {timeout_s:g} s")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_flight_cut_short_leaves_a_readable_recording(tmp_path, sig):
    """SIGTERM lands first and closes the file; SIGKILL leaves it readable."""
    port = free_udp_port()
    fly = _fly_process(tmp_path, port)
    sitl = _sitl(port)
    try:
        _wait_into_the_mission(tmp_path / "f.rrd", fly)
        os.kill(fly.pid, sig)
        out, err = fly.communicate(timeout=60)
    finally:
        stop_sitl(fly)
        stop_sitl(sitl)
    rec = read_recording(tmp_path / "f.rrd")
    assert len(rec.flown_t) > 100 and len(rec.planned_t) > 20
    if sig == signal.SIGTERM:
        assert fly.returncode == 130, (out, err[-2000:])  # interrupted, landed
        assert verify_recording(tmp_path / "f.rrd")[0]
        assert rec.outcome is not None and rec.outcome["outcome"] == "interrupted"
    else:
        assert fly.returncode == -signal.SIGKILL
        assert rec.outcome is None  # killed before it could say how it ended
