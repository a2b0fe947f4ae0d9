"""The layout as the viewers draw it: native (Xvfb) and web (headless Chromium).

Flight tier: these start the Rerun viewer, Xvfb, a browser and the
``offboard view --web`` command. Each skips, saying what is missing, where
the display stack (Xvfb and a Vulkan driver) or Chromium is not installed
(Debian: ``apt-get install xvfb mesa-vulkan-drivers chromium``).
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from synthetic_flight import table_4_2_flight, write_synthetic_flight

from offboard.recording import read_recording, record_swarm
from offboard.recording.viewing.browser_check import chromium_missing, load_page
from offboard.recording.viewing.render import (
    blank_fraction,
    display_stack_missing,
    free_tcp_port,
    render_tabs,
    viewer_session,
)
from offboard.recording.viewing.viewer import viewer_command
from offboard.swarm.separation import SwarmPaths

pytestmark = [pytest.mark.flight, pytest.mark.timeout(400)]

ROOT = Path(__file__).resolve().parents[2]
T0 = 50.0
BLANK = 0.95
"""A screenshot whose most common colour covers more than this is blank."""
SUMMARY = {
    "outcome": "completed",
    "tracking_rms_m": 0.01,
    "tracking_max_m": 0.02,
    "fuel_planned": 39.5,
    "fuel_used": 39.4,
}


@pytest.fixture(scope="module")
def flight_file(tmp_path_factory) -> Path:
    """A synthetic flight of table_4_2 (the reference plus a wobble), closed."""
    path = tmp_path_factory.mktemp("render") / "flight.rrd"
    write_synthetic_flight(path, table_4_2_flight(), T0, SUMMARY,
                           {"planner": {"total_ms": 5.0}}, drain_every=None,
                           with_vehicle=True)  # fmt: skip
    return path


def _mission_middle(path: Path) -> float:
    mission = next(s for s in read_recording(path).segments if s.name == "mission")
    return (mission.start_s + mission.end_s) / 2


def test_the_flight_layout_renders_with_data_in_every_view(flight_file, tmp_path):
    reason = display_stack_missing()
    if reason is not None:
        pytest.skip(f"no display stack for the native viewer: {reason}")
    with viewer_session(flight_file) as session:
        result = render_tabs(session, tmp_path, at_s=_mission_middle(flight_file))
    assert result.empty_views == {}
    assert result.scene_blank_fraction < BLANK
    tabs = [p for p in result.screenshots if p.name.startswith("tab-")]
    assert {"tab-position.png", "tab-tracking.png", "tab-metadata.png"} <= {
        p.name for p in tabs
    }
    for shot in tabs:
        assert blank_fraction(shot.read_bytes()) < BLANK, shot.name


def test_the_swarm_layout_renders_with_data_in_every_view(tmp_path):
    reason = display_stack_missing()
    if reason is not None:
        pytest.skip(f"no display stack for the native viewer: {reason}")
    t = np.linspace(-2.0, 6.0, 401)
    names = ("cf1", "cf2", "cf3")
    tracks = {
        n: (t, np.stack([np.cos(t / 3 + k), np.sin(t / 3 + k), 1 + 0 * t], axis=1))
        for k, n in enumerate(names)
    }
    d = np.linalg.norm(tracks["cf1"][1] - tracks["cf2"][1], axis=1)
    paths = SwarmPaths(names, tracks, tracks, (t, d))
    summary = {
        "outcome": "completed",
        "separation": {
            "mission": {"pair": ["cf1", "cf2"], "at_s": 1.0, "min_m": float(d.min())}
        },
    }
    path = record_swarm(
        tmp_path / "swarm.rrd",
        paths,
        (np.array([-2.0, -2.0, 0.0]), np.array([2.0, 2.0, 2.0])),
        0.45,
        summary,
    )
    with viewer_session(path) as session:
        result = render_tabs(session, tmp_path / "shots", at_s=1.0)
    assert result.empty_views == {}
    assert result.scene_blank_fraction < BLANK


def test_compacted_file_is_near_the_lower_bound_rrd_stats_reports(flight_file):
    done = subprocess.run(
        [*viewer_command(), "rrd", "stats", str(flight_file)],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    bound = int(re.search(r"lower bound:\s*(\d+)", done.stdout).group(1))
    effective = int(re.search(r"effective:\s*(\d+)", done.stdout).group(1))
    print(f"rrd stats: {effective} time chunks, lower bound {bound}")
    assert effective <= bound + 2


def test_the_web_viewer_shows_the_recording_in_headless_chromium(flight_file, tmp_path):
    reason = chromium_missing()
    if reason is not None:
        pytest.skip(f"no browser for the web viewer: {reason}")
    web, grpc = free_tcp_port(), free_tcp_port()
    cmd = [
        sys.executable,
        "-m",
        "offboard",
        "view",
        str(flight_file),
        "--web",
        "--port",
        str(web),
        "--grpc-port",
        str(grpc),
    ]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        assert line.startswith("web viewer: http://127.0.0.1:"), line
        url = line.removeprefix("web viewer: ")
        assert f"127.0.0.1%3A{grpc}%2Fproxy" in url
        check = load_page(url, wait_s=30.0)
        (tmp_path / "web.png").write_bytes(check.screenshot)
        assert blank_fraction(check.screenshot) < BLANK
        assert check.errors == []
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
