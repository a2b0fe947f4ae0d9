"""``offboard swarm``: four vehicles of one fleet SITL, planned jointly, flown together.

The fleet emulator runs as a subprocess (``sitl --vehicles 4``, a port each)
at SPEED; the swarm runner flies one runner process per vehicle over real
UDP on loopback (the swap through the demo, which writes every file too).
"""

import json
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from offboard.demo import run_demo
from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.mission.swarm_file import load_swarm
from offboard.recording import read_recording, recording_entity_paths
from offboard.swarm.runner import SwarmConfig, SwarmFlight
from offboard.swarm.separation import Tracks, separation

pytestmark = pytest.mark.timeout(120)
SPEED = 1.0
"""Real time: four runner processes (about 1 ms of CPU per setpoint each)
and the fleet share 2 cores with everything else; at 2x a busy machine
starves a setpoint stream past the vehicles' 0.4 s offboard-loss timeout."""


def _sitl(links, starts, sysid: int = 1) -> subprocess.Popen:
    """A fleet on ``links`` (ids 1..M), or one vehicle with ``sysid``."""
    extra = ["--sysid", str(sysid)] if len(links) == 1 else []
    log = tempfile.TemporaryFile(mode="w+")
    process = start_sitl(links, [(s[0], s[1], 0.0) for s in starts], stderr=log,
                         stdout=None, profile=DEMO_PROFILE, speed=SPEED, seed=1,
                         extra=extra)  # fmt: skip
    process.log = log  # type: ignore[attr-defined]
    return process


def _log(process: subprocess.Popen) -> str:
    process.log.seek(0)  # type: ignore[attr-defined]
    return process.log.read()  # type: ignore[attr-defined]


@contextmanager
def swarm_flight(swarm: str, **config) -> Iterator[SwarmFlight]:
    """A swarm flight bound to loopback ports; its links closed at the end."""
    lines: list[str] = []
    flight = SwarmFlight(
        SwarmConfig(swarm=swarm, connect=("udpin:127.0.0.1:0",) * 4, **config),
        progress=lines.append,
    )
    flight.lines = lines  # type: ignore[attr-defined]
    try:
        yield flight
    finally:
        flight.close()


def _links(flight: SwarmFlight) -> list[str]:
    return [f"udpout:127.0.0.1:{r.link.local_address[1]}" for r in flight.runners]


@pytest.mark.flight
def test_swap4_demo_flies_together_keeps_its_separation_and_records_all(tmp_path):
    """``offboard demo --mission swap4``: all complete, flown separation >= required.

    The missions start together, every vehicle tracks its plan, and the
    recordings hold every vehicle (the swarm's under ``/vehicles/<name>``).
    """
    out = tmp_path
    outcome, files = run_demo(out, "swap4", speed=SPEED, progress=lambda _: None)
    summary = json.loads((out / "summary.json").read_text())
    swarm = load_swarm("swap4")
    per = summary["per_vehicle"]
    assert outcome.value == "completed", (summary["reason"], per)
    assert all(per[n]["outcome"] == "completed" for n in swarm.vehicle_names)
    assert "contact:" not in (out / "sitl.log").read_text()  # no collision
    sep = summary["separation"]
    required = swarm.min_separation_m
    planned = summary["planner"]["min_separation_planned_m"]
    assert planned >= required + 0.05 - 1e-3  # planned with the margin
    assert summary["min_separation_flown_m"] >= required
    assert abs(summary["min_separation_flown_m"] - planned) < 0.05
    assert sep["mission"]["window_s"] > 0.95 * 6.0  # the whole mission, vehicle s
    assert sep["mission_start_skew_s"] < 0.05  # a few ticks
    for name in swarm.vehicle_names:
        assert per[name]["segments"] == [
            "takeoff", "wait", "mission", "hold", "land", "touchdown"
        ]  # fmt: skip
        assert summary["tracking_rms_m"][name] < 0.05
        assert per[name]["final_error_m"] < 0.05
        rec = read_recording(out / f"flight-{name}.rrd")
        assert rec.outcome is not None and rec.outcome["outcome"] == "completed"
    entities = recording_entity_paths(out / "swarm.rrd")
    for name in swarm.vehicle_names:
        for part in ("plan", "flown", "position"):
            assert f"/vehicles/{name}/{part}" in entities
    assert "/series/separation/flown" in entities
    assert out / "figures" / "swarm_plan_view.png" in files
    assert all(f.stat().st_size > 0 for f in files)


@pytest.mark.flight
def test_one_vehicle_lost_the_others_land():
    """cf4's emulator dies while the swarm assembles: cf1-cf3 land and disarm."""
    with swarm_flight("swap4", start_timeout_s=60.0) as flight:
        starts = [m.start_position for m in flight.swarm.missions]
        links = _links(flight)
        fleet = _sitl(links[:3], starts[:3])
        lone = _sitl(links[3:], starts[3:], sysid=4)
        try:
            import threading

            out: dict = {}
            thread = threading.Thread(target=lambda: out.update(flight.run().to_json()))
            thread.start()
            while not any("cf4: armed" in line for line in flight.lines):
                assert thread.is_alive()
                thread.join(timeout=0.05)
            thread.join(timeout=1.0 / SPEED)  # cf4 climbs
            lone.kill()
            thread.join(timeout=60)
            assert not thread.is_alive()
        finally:
            stop_sitl(fleet)
            stop_sitl(lone)
    per = out["per_vehicle"]
    assert per["cf4"]["outcome"] == "telemetry_lost"
    assert out["outcome"] == "failed" and out["reason"].startswith("cf4 ended")
    for name in ("cf1", "cf2", "cf3"):
        assert per[name]["outcome"] == "interrupted", per[name]
        assert "landed and disarmed" in per[name]["reason"]
    log = _log(fleet)
    for k in (1, 2, 3):
        assert f"vehicle {k}: disarmed" in log


def test_separation_across_two_clocks_against_closed_form():
    """Two vehicles, clocks at 2x booted 0.5 s apart, jittered wall stamps.

    A flies x = w - 2, B flies x = 2 - w at y = 0.3 (w wall s): the closest
    approach is 0.3 m at w = 2 s, which is t = 4 s on A's clock.
    """
    rng = np.random.default_rng(1)
    tracks = Tracks(["a", "b"])
    for w in np.arange(0.0, 4.0, 0.005):
        stamp = w + rng.uniform(0.0, 0.002)  # scheduling delay
        tracks.add("a", 2.0 * w, "mission", [w - 2.0, 0.0, 1.0], wall=stamp)
        tracks.add("b", 2.0 * (w - 0.5), "mission", [2.0 - w, 0.3, 1.0], wall=stamp)
    sep = separation(tracks)
    assert sep["mission"]["min_m"] == pytest.approx(0.3, abs=1e-4)
    assert sep["mission"]["pair"] == ["a", "b"]
    assert sep["mission"]["at_s"] == pytest.approx(4.0, abs=0.02)
    assert sep["mission"]["window_s"] == pytest.approx(8.0, abs=0.02)
    assert sep["mission_start_skew_s"] == pytest.approx(0.0, abs=0.01)
