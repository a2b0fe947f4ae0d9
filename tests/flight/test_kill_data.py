"""Nothing lost: the runner's tlog and recording after SIGINT, SIGTERM, SIGKILL.

A real ``offboard fly`` process (``--tlog``, ``--record``) flies Table 4.2
against the SITL and is signalled mid-mission. SIGINT and SIGTERM land
first and close both files (exit 130). After SIGKILL both are still
readable (the tlog by pymavlink, the recording by ``read_recording``) and
at most the last 0.5 s (wall) is missing from each: the tlog's records are
UNIX-stamped, so its loss is measured against the wall time of the kill;
the recording is on vehicle time, so its loss is measured against the last
setpoint the SITL received (from the SITL's own tlog), divided by the
speed-up.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from fault_checks import setpoint_stamps, tlog_record_times
from fly_harness import SPEED
from ports import free_udp_port

from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.recording import read_recording, verify_recording

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]

MAX_LOST_S = 0.5


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=["INT", "TERM", "KILL"])  # fmt: skip
def test_runner_files_survive_the_signal(tmp_path, sig):
    port = free_udp_port()
    tlog, rrd, sitl_tlog = tmp_path / "f.tlog", tmp_path / "f.rrd", tmp_path / "s.tlog"
    fly_cmd = [sys.executable, "-m", "offboard", "fly", "table_4_2", "--connect",
               f"udpin:127.0.0.1:{port}", "--tlog", str(tlog), "--record", str(rrd),
               "--json"]  # fmt: skip
    fly = subprocess.Popen(fly_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)  # fmt: skip
    sitl = start_sitl([f"udpout:127.0.0.1:{port}"], [(-1.0, -1.0, 0.0)],
                      stdout=None, profile=DEMO_PROFILE, speed=SPEED, seed=1,
                      extra=["--tlog", str(sitl_tlog)])  # fmt: skip
    try:
        for line in fly.stderr:
            if " s mission " in line:
                break
        time.sleep(0.3)
        sent_wall = time.time()
        os.kill(fly.pid, sig)
        out, _ = fly.communicate(timeout=60)
        if sig == signal.SIGKILL:
            time.sleep(0.5)  # the SITL logs what it last received
    finally:
        stop_sitl(fly)
        stop_sitl(sitl)
    records = tlog_record_times(tlog)  # pymavlink reads it
    assert len(records) > 500
    flown = read_recording(rrd)
    assert len(flown.flown_t) > 100 and len(flown.planned_t) > 20
    if sig != signal.SIGKILL:
        assert fly.returncode == 130
        assert json.loads(out)["outcome"] == "interrupted"
        ok, text = verify_recording(rrd)
        assert ok, text
        assert flown.outcome is not None and flown.outcome["outcome"] == "interrupted"
        assert records[-1] > sent_wall  # it went on logging through the landing
        return
    assert fly.returncode == -signal.SIGKILL
    tlog_lost = sent_wall - records[-1]
    last_received = setpoint_stamps(sitl_tlog).max()
    rec_lost = (last_received - flown.flown_t[-1]) / SPEED
    print(f"SIGKILL: tlog {len(records)} records, last {1e3 * tlog_lost:.0f} ms "
          f"lost; recording {len(flown.flown_t)} ticks, last "
          f"{1e3 * rec_lost:.0f} ms (wall) lost")  # fmt: skip
    assert tlog_lost <= MAX_LOST_S
    assert rec_lost <= MAX_LOST_S
