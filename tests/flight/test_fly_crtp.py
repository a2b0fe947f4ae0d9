"""offboard fly over CRTP: an emulated Crazyflie without MAVLink, through real cflib.

The SITL runs ``--link none --crtp udp:127.0.0.1:PORT`` (accelerated), the
runner dials ``udp://127.0.0.1:PORT`` through cflib (the code path of a
Crazyradio's ``radio://``) and flies on the Crazyflie's own estimate (its
``stateEstimate`` log). Every profile; the tracking bounds are those of
the MAVLink flight tests (``test_fly.py``).
"""

import json
import math
import subprocess
import sys
import time

import pytest
from crtp_harness import (
    SPEED,
    crtp_flight,
    crtp_sitl,
    log_samples,
    mission_for,
    setpoint_rate_hz,
)

from offboard.flight.link.crtp_telemetry import (
    ATTITUDE_BLOCK,
    ESTIMATE_BLOCK,
    LOG_BLOCKS,
)
from offboard.recording import read_recording, verify_recording
from protocol.crtp.packet_log import read_packet_log

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]
PROFILES = ["cf1-2014", "cf21"]
THRUST = LOG_BLOCKS[ATTITUDE_BLOCK].index("stabilizer.thrust")
ROLL, PITCH = 0, 1  # stabilizer.roll, stabilizer.pitch: degrees
Z = LOG_BLOCKS[ESTIMATE_BLOCK].index("stateEstimate.z")


@pytest.mark.parametrize("profile", PROFILES)
def test_a_thesis_mission_flies_over_crtp_end_to_end(tmp_path, profile):
    """``offboard fly table_4_2 --connect udp://...``: the MAVLink flights' bounds.

    The command line as a user runs it, exit 0; the summary names the link
    and the source; the CRTP packet log holds the unlock (thrust 0 first)
    and the setpoints at 100 per vehicle second; the recording verifies.
    """
    mission = mission_for("table_4_2", profile, tmp_path)
    crtplog, rrd = tmp_path / "f.crtplog", tmp_path / "f.rrd"
    with crtp_sitl((-1.0, -1.0, 0.0), profile) as (_, port):
        fly = subprocess.run(
            [sys.executable, "-m", "offboard", "fly", mission, "--connect",
             f"udp://127.0.0.1:{port}", "--profile", profile, "--tlog",
             str(crtplog), "--record", str(rrd), "--json"],
            capture_output=True, text=True, timeout=90,
        )  # fmt: skip
    assert fly.returncode == 0, fly.stderr[-2000:]
    summary = json.loads(fly.stdout)
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["link"] == "crtp"
    assert summary["position_source"] == "vehicle"  # the stateEstimate log
    assert summary["profile"] == profile
    assert summary["segments"] == ["takeoff", "mission", "hold", "land", "touchdown"]
    assert summary["final_error_m"] < 0.05
    assert summary["tracking_rms_m"] < 0.03
    assert summary["tracking_max_m"] < 0.06
    assert abs(summary["fuel_used"] / summary["fuel_planned"] - 1) < 0.1
    # 100 Hz; 84-100 measured on a loaded 2-core machine (cflib's threads and
    # the accelerated SITL share it; a 3 ms stall at 3x costs a tick): 15 %
    assert summary["loop"]["rate_hz"] == pytest.approx(100, rel=0.15)
    assert "connected to udp://127.0.0.1" in fly.stderr
    assert "CRTP/stateEstimate" in fly.stderr
    packets = read_packet_log(crtplog)
    sent, rate, first_thrust = setpoint_rate_hz(packets)
    assert first_thrust == 0  # the unlock: thrust 0 before any other
    assert sent >= 0.95 * 100 * summary["flight_time_s"]
    assert rate == pytest.approx(100, rel=0.15)  # per vehicle second
    received = [p.data for p in packets if p.direction == 0]
    for block_id in (1, 2):  # cflib numbers the runner's two blocks from 1
        t = [s.t for s in log_samples(received, block_id)]
        assert len(t) > 1000
        assert (len(t) - 1) / (t[-1] - t[0]) == pytest.approx(100, rel=0.02)
    ok, text = verify_recording(rrd)
    assert ok, text
    rec = read_recording(rrd)
    assert rec.outcome is not None and rec.outcome["outcome"] == "completed"
    assert rec.metadata["link"] == "crtp"
    assert rec.metadata["position_stream"]["stream"] == "CRTP/stateEstimate"
    print(f"{profile} over CRTP: rms {1e3 * summary['tracking_rms_m']:.1f} mm, max "
          f"{1e3 * summary['tracking_max_m']:.1f} mm, {sent} setpoints at "
          f"{rate:.1f}/s")  # fmt: skip


@pytest.mark.parametrize("profile", PROFILES)
def test_a_lost_crtp_link_leaves_the_vehicle_to_its_watchdog(tmp_path, profile):
    """The radio goes out of range mid-mission (the relay drops both ways).

    The runner ends ``telemetry_lost`` half a second later, its recording
    and packet log written out; the vehicle, which keeps streaming its logs
    into the void, levels out 0.5 s after its last setpoint with the thrust
    kept, and stops its motors after 2 s: its own watchdog, no runner.
    """
    mission = mission_for("table_4_2", profile, tmp_path)
    crtplog, rrd = tmp_path / "f.crtplog", tmp_path / "f.rrd"
    with crtp_flight(mission, profile, relay=True, tlog=crtplog, record=rrd) as flight:
        relay = flight.relay
        assert relay is not None
        thread, out = flight.run_in_thread()
        while not any(" s mission " in line for line in flight.log):
            time.sleep(0.01)
            assert thread.is_alive(), flight.log[-5:]
        relay.drop()
        thread.join(timeout=20)
        assert not thread.is_alive()
        time.sleep(3.0 / SPEED)  # the watchdog's 2 s cut, then some
        blocks = {name: lc.id for name, lc in flight.runner.vehicle.log_configs.items()}
    assert out["outcome"] == "telemetry_lost", out["reason"]
    silence = float(out["reason"].split("for ")[1].split(" s")[0])
    assert 0.5 <= silence < 0.5 + 0.1 * SPEED  # vehicle s: the limit, one tick late
    assert any("watchdog levels out" in line for line in flight.log)
    after = [data for _, data in relay.after_drop]
    attitude = log_samples(after, blocks[ATTITUDE_BLOCK])
    estimate = log_samples(after, blocks[ESTIMATE_BLOCK])
    assert attitude and estimate
    dropped = attitude[0].t  # the last setpoint reached it about now
    level = [s for s in attitude if dropped + 1.0 <= s.t <= dropped + 1.9]
    assert level, "no samples in the level-out window"
    assert all(s.values[THRUST] > 0 for s in level)  # thrust kept
    # the onboard estimate's attitude (the realistic vehicle's Mahony filter
    # settles its lean at its 0.4/s tilt correction): 2.1 deg seen in CI
    assert max(abs(s.values[ROLL]) + abs(s.values[PITCH]) for s in level) < 3.0
    cut = [s for s in attitude if s.t >= dropped + 2.1]
    assert cut and all(s.values[THRUST] == 0 for s in cut)  # motors stopped
    assert estimate[-1].values[Z] < 0.05  # and it came down
    rec = read_recording(rrd)
    assert rec.outcome is not None and rec.outcome["outcome"] == "telemetry_lost"
    assert verify_recording(rrd)[0]
    packets = read_packet_log(crtplog)
    sent, _, _ = setpoint_rate_hz(packets)
    assert sent > 100 * 4  # the stream up to the loss, written out
    assert math.isnan(out["flight_time_s"])  # never disarmed by the runner
