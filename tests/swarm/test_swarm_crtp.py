"""A swarm over CRTP: a fleet of CRTP-only Crazyflies, one cflib link per vehicle.

The fleet emulator serves vehicle k on CRTP port P + k - 1 and speaks no
MAVLink (``sitl --vehicles M --link none --crtp udp:127.0.0.1:P``); every
runner process dials its own vehicle through cflib. Real time, as the
MAVLink swarm tests (``test_swarm_flight.py``: the runners and the fleet
share 2 cores).
"""

import json
import subprocess
import sys

import pytest
from crtp_harness import setpoint_rate_hz

from offboard.demo import run_demo
from offboard.demo.sitl_process import (
    DEMO_PROFILE,
    NO_MAVLINK,
    crtp_url,
    free_udp_ports,
    running_sitl,
    wait_for_crtp,
)
from offboard.flight.link import LinkKind
from offboard.mission.file import resolve_mission
from offboard.mission.swarm_file import load_swarm
from offboard.recording import read_recording
from protocol.crtp.packet_log import read_packet_log

pytestmark = [pytest.mark.flight, pytest.mark.timeout(150)]
SPEED = 1.0


def swap2(folder) -> str:
    """swap4's first two vehicles: they cross the middle of the room."""
    text = resolve_mission("swap4").read_text()
    head = text.split("[[vehicles]]")[:3]
    path = folder / "swap2.toml"
    path.write_text("[[vehicles]]".join(head).replace('"swap4"', '"swap2"'))
    return str(path)


def check_flown(summary: dict, swarm_name: str) -> None:
    """Every vehicle completed over CRTP on its estimate, apart and on its plan."""
    swarm = load_swarm(swarm_name)
    per = summary["per_vehicle"]
    assert summary["outcome"] == "completed", (summary["reason"], per)
    assert summary["min_separation_flown_m"] >= swarm.min_separation_m
    assert summary["separation"]["mission_start_skew_s"] < 0.05
    for name in swarm.vehicle_names:
        assert per[name]["outcome"] == "completed", per[name]["reason"]
        assert per[name]["link"] == "crtp"
        assert per[name]["position_source"] == "vehicle"
        assert per[name]["segments"] == [
            "takeoff", "wait", "mission", "hold", "land", "touchdown"
        ]  # fmt: skip
        assert summary["tracking_rms_m"][name] < 0.05
        assert per[name]["final_error_m"] < 0.05


def test_demo_of_a_swarm_over_crtp(tmp_path):
    """``offboard demo --mission SWARM --link crtp``: a link per vehicle, every file."""
    swarm = swap2(tmp_path)
    out = tmp_path / "out"
    outcome, files = run_demo(out, swarm, speed=SPEED, progress=lambda _: None,
                              link=LinkKind.CRTP)  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert outcome.value == "completed", summary
    check_flown(summary, swarm)
    for name in ("cf1", "cf2"):
        log = out / "tlogs" / f"{name}.crtplog"
        assert log in files
        sent, rate, first_thrust = setpoint_rate_hz(read_packet_log(log))
        assert first_thrust == 0 and rate == pytest.approx(100, rel=0.15)
        rec = read_recording(out / f"flight-{name}.rrd")
        assert rec.outcome is not None and rec.outcome["outcome"] == "completed"
        assert rec.metadata["link"] == "crtp"
    assert not list((out / "tlogs").glob("*.tlog"))


def test_offboard_swarm_over_crtp_from_one_base_uri(tmp_path):
    """``offboard swarm swap4 --connect udp://127.0.0.1:P``: vehicle k on P + k - 1."""
    swarm = load_swarm("swap4")
    base = free_udp_ports(swarm.size)
    starts = [(m.start_position[0], m.start_position[1], 0.0) for m in swarm.missions]
    with running_sitl([NO_MAVLINK] * swarm.size, starts, profile=DEMO_PROFILE,
                      speed=SPEED, crtp=crtp_url(base)) as sitl:  # fmt: skip
        for k in range(swarm.size):
            wait_for_crtp(base + k, sitl)
        fly = subprocess.run(
            [sys.executable, "-m", "offboard", "swarm", "swap4", "--connect",
             f"udp://127.0.0.1:{base}", "--tlog-dir", str(tmp_path), "--json"],
            capture_output=True, text=True, timeout=120,
        )  # fmt: skip
    assert fly.returncode == 0, fly.stderr[-3000:]
    check_flown(json.loads(fly.stdout), "swap4")
    for k, name in enumerate(swarm.vehicle_names):
        assert f"{name}: connected to udp://127.0.0.1:{base + k}" in fly.stderr
        assert (tmp_path / f"{name}.crtplog").stat().st_size > 0
