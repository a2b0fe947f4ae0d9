"""In-flight replanning against the SITL: a gust, a moving target, a refused target.

Real runner, real SITL subprocess at --speed 3, real MAVLink over UDP on
127.0.0.1; the target is tools/target_sim.py as a subprocess.
"""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from fly_harness import SPEED, sitl_and_runner

from offboard.demo.sitl_process import stop_sitl
from offboard.replanning import ReplanSettings

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]

ROOT = Path(__file__).resolve().parents[2]
GUST = ("--gust", "7.6", "8.2", "0.07", "0", "0")
"""0.07 N east (3.7 m/s^2 on 19 g) for 0.6 vehicle s, early in the mission
segment (it starts about 7.3 s after the SITL: connect, 1 s of idle
setpoints, arming, a 4.3 s take-off)."""
TARGET_SYSID = 42

FOLLOW = """
name = "follow"
# 10 s of following a target at 1.5 m; the height band keeps the
# fuel-optimal replans from hopping towards the ceiling
description = "follow a target for 10 s"
[vehicle]
mass = 0.019
thrust_min = 0.028
thrust_max = 0.279
tilt_max_deg = 45.0
[time]
tf = 10.0
steps = 125
[room]
lower = [-2.5, -2.5, 0.0]
upper = [2.5, 2.5, 3.0]
[start]
position = [0.6, 0.0, 1.5]
velocity = [0.0, 0.0, 0.0]
[final]
position = [0.6, 0.0, 1.5]
velocity = [0.0, 0.0, 0.0]
[[corridors]]
name = "height band"
start = 0.0
end = 10.0
lower = ["free", "free", 1.4]
upper = ["free", "free", 1.6]
"""


def _target_sim(port: int, *shape: str) -> subprocess.Popen:
    cmd = [sys.executable, str(ROOT / "tools" / "target_sim.py"),
           "--to", f"udpout:127.0.0.1:{port}", "--sysid", str(TARGET_SYSID),
           "--time-scale", str(SPEED), "--duration", "200", *shape]  # fmt: skip
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL)


def _fly_with_target(mission: str, settings: ReplanSettings, *shape: str):
    with sitl_and_runner(mission, replan=settings, target_sysid=TARGET_SYSID,
                         target_link="udpin:127.0.0.1:0") as flight:  # fmt: skip
        sim = _target_sim(flight.runner.target_link.local_address[1], *shape)
        try:
            return flight.runner.run().to_json(), flight
        finally:
            stop_sitl(sim)


def test_a_gust_is_recovered_with_replanning_and_not_without():
    """The same push: the stale plan's tracking diverges, the replanned flight lands.

    Without replanning the tracker saturates chasing the stale plan and the
    error passes the 0.5 m limit (the vehicle's failsafe lands it where it
    is); with replanning at 20 Hz the plan follows the vehicle and takes
    it to the final state.
    """
    with sitl_and_runner("table_4_2", *GUST) as flight:
        stale = flight.runner.run().to_json()
        stale_end = np.asarray(flight.runner.state.position_world)
        final = flight.runner.mission.final_position
    with sitl_and_runner("table_4_2", *GUST, replan=ReplanSettings()) as flight:
        replanned = flight.runner.run().to_json()
    stale_m = float(np.linalg.norm(stale_end - final))
    assert stale["outcome"] == "tracking_diverged", stale["reason"]
    assert stale_m > 0.05
    assert replanned["outcome"] == "completed", replanned["reason"]
    assert replanned["final_error_m"] < 0.05
    r = replanned["replan"]
    # most replans taken: the gust makes some tails infeasible, 6-21 of about
    # 58 in repeated flights of this and last session's code (accepted 29-53)
    assert r["accepted"] > sum(r["rejected"].values()) and not r["failed"]
    print(f"gust: without replanning ends {stale_m:.3f} m from the final state "
          f"({stale['reason']}); with: {replanned['final_error_m']:.3f} m "
          f"(arrival {replanned['arrival_error_m']:.3f} m), {r}")  # fmt: skip


def test_following_a_target_on_a_circle(tmp_path):
    """A target at 0.3 m/s on a 0.6 m circle: within 0.2 m RMS, 0.3 m max after 3 s.

    The bound is the receding horizon's lag: every replan arrives at the
    target's predicted state 1 s ahead, so the vehicle trails the target.
    """
    mission = tmp_path / "follow.toml"
    mission.write_text(textwrap.dedent(FOLLOW))
    summary, _ = _fly_with_target(str(mission), ReplanSettings(), "circle",
                                  "--center", "0", "0", "1.5", "--radius", "0.6",
                                  "--speed", "0.3")  # fmt: skip
    assert summary["outcome"] == "completed", summary["reason"]
    r = summary["replan"]
    assert r["target_messages"] > 100 and r["target_ignored"] == 0
    assert r["target_samples"] > 300  # 3 s of the 10 s at 100 Hz, at least
    assert r["target_rms_m"] < 0.2
    assert r["target_max_m"] < 0.3
    print(f"follow: {r}")


def test_a_target_outside_the_room_keeps_the_plan_then_holds():
    """Target 3.5 m beyond the wall: every replan refused, the plan kept, then a hold.

    The runner flies the last good plan (the original) while replans are
    rejected, and after max_failures in a row holds, lands, disarms and ends
    with REPLAN_FAILED.
    """
    settings = ReplanSettings(max_failures=10)
    summary, flight = _fly_with_target("table_4_2", settings, "circle",
                                       "--center", "6", "0", "1.5",
                                       "--radius", "0.1")  # fmt: skip
    assert summary["outcome"] == "replan_failed"
    assert "held, landed and disarmed" in summary["reason"]
    r = summary["replan"]
    assert r["accepted"] == 0 and r["failed"]
    assert r["rejected"]["outside_room"] == 10
    assert summary["tracking_max_m"] < 0.1  # the original plan, flown as planned
    assert any("replanning failed: holding" in line for line in flight.log)
    assert [s.name for s in flight.runner.flight.segments][-3:] == [
        "hold",
        "land",
        "touchdown",
    ]
