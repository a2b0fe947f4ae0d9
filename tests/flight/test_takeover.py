"""The runner killed mid-flight; a new runner takes the flying vehicle over."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
from fault_checks import failsafe_time, setpoint_stamps, sitl_events
from fly_harness import SPEED
from ports import free_udp_port
from pymavlink import mavutil

from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner
from offboard.guidance.thrust_map import load_thrust_map
from protocol.enums import MavCmd

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]


def _setpoints(tlog) -> list:
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    out = []
    while (msg := log.recv_match(type="SET_ATTITUDE_TARGET")) is not None:
        out.append(msg)
    log.close()
    return out


def _arm_commands(tlog) -> list:
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    out = []
    while (msg := log.recv_match(type="COMMAND_LONG")) is not None:
        if msg.command == MavCmd.COMPONENT_ARM_DISARM and msg.param1 == 1:
            out.append(msg)
    log.close()
    return out


def _tilt_deg(q) -> float:
    """Tilt of the body z axis from the vertical for q = [w, x, y, z] (NED/FRD)."""
    w, x, y, z = q
    return math.degrees(math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y)))))


def test_killed_runner_failsafe_then_takeover_lands_without_rearm(tmp_path):
    """SIGKILL in the hold: AUTO.LAND; a new runner takes over, lands, disarms.

    The vehicle arms once only; the new runner sends no ARM; its first
    command is hover at the current state (thrust within 10 % of the hover
    thrust of the thrust map, tilt under 5 degrees).
    """
    port = free_udp_port()
    first_tlog, second_tlog = tmp_path / "first.tlog", tmp_path / "second.tlog"
    sitl_tlog = tmp_path / "sitl.tlog"  # what the vehicle received, kept on SIGTERM
    fly = [sys.executable, "-m", "offboard", "fly", "table_4_2", "--connect",
           f"udpin:127.0.0.1:{port}", "--tlog", str(first_tlog)]  # fmt: skip
    with tempfile.TemporaryFile(mode="w+") as err:
        first = subprocess.Popen(fly, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                 text=True)  # fmt: skip
        sitl = start_sitl([f"udpout:127.0.0.1:{port}"], [(-1.0, -1.0, 0.0)],
                          stderr=err, stdout=None, profile=DEMO_PROFILE,
                          speed=SPEED, seed=1,
                          extra=["--tlog", str(sitl_tlog)])  # fmt: skip
        try:
            for line in first.stderr:  # the first runner's progress
                if " s hold " in line:
                    break
            first.send_signal(signal.SIGKILL)
            first.wait(timeout=10)
            killed_wall = time.monotonic()
            while time.monotonic() - killed_wall < 2.0:  # the vehicle's failsafe
                err.seek(0)
                if failsafe_time(sitl_events(err.read())) is not None:
                    break
                time.sleep(0.02)
            log: list[str] = []
            config = FlyConfig(mission="table_4_2", tlog=second_tlog,
                               connect=f"udpin:127.0.0.1:{port}")  # fmt: skip
            second = Runner(config, progress=log.append)
            summary = second.run().to_json()
            time.sleep(0.3)
        finally:
            stop_sitl(first)
            stop_sitl(sitl)
        err.seek(0)
        events = sitl_events(err.read())
    assert summary["outcome"] == "taken_over", (summary["reason"], log)
    assert summary["takeover"] is True
    assert summary["segments"][0] == "land"
    texts = [text for _, text in events]
    assert texts.count("armed") == 1, events  # never re-armed
    assert not _arm_commands(second_tlog)
    t_kill_failsafe = failsafe_time(events)
    received = setpoint_stamps(sitl_tlog)  # the killed runner's own tlog lacks its
    last_first = received[received < t_kill_failsafe].max()  # unflushed tail
    assert t_kill_failsafe is not None and 0 < t_kill_failsafe - last_first <= 0.5
    offboard_again = [t for t, text in events if text == "mode OFFBOARD"]
    assert len(offboard_again) == 2 and offboard_again[1] > t_kill_failsafe
    assert any(t > offboard_again[1] and text.startswith("disarmed")
               for t, text in events), events  # fmt: skip
    # no jump: the takeover's first command is hover at the current state
    sent = _setpoints(second_tlog)
    hover = load_thrust_map("cf1-2014").normalized_from_force(0.019 * 9.81)
    first_sp = sent[0]
    assert abs(first_sp.thrust / hover - 1) < 0.1, (first_sp.thrust, hover)
    assert _tilt_deg(first_sp.q) < 5.0
    thrusts = np.array([sp.thrust for sp in sent[:20]])
    assert np.ptp(thrusts) < 0.1 * hover
    print(f"takeover: failsafe {t_kill_failsafe - last_first:.3f} s after the "
          f"last setpoint, OFFBOARD again at t = {offboard_again[1]:.2f} s, first "
          f"thrust {first_sp.thrust:.3f} (hover {hover:.3f}), flight rms "
          f"{1e3 * summary['flight_rms_m']:.1f} mm")  # fmt: skip
