"""The SITL's tlog after SIGINT, SIGTERM and SIGKILL: readable, and what is lost.

The vehicle streams (telemetry at up to 100 Hz, the client's PINGs), so
the tlog has a record every few ms; the time between the last record and
the signal is what a stop costs. A clean stop (SIGINT, SIGTERM) flushes
everything; SIGKILL leaves at most the last ``FLUSH_INTERVAL_S`` (0.25 s)
of buffered records, within the 0.5 s bound.
"""

import signal
import time

import pytest
from pymavlink import mavutil
from sitl_harness import sitl_client

from protocol.messages import Ping

pytestmark = [pytest.mark.flight, pytest.mark.timeout(60)]
MAX_LOST_S = 0.5


def read_tlog(path) -> tuple[int, float, set[str]]:
    """(frames, last record's UNIX time [s], message types) via pymavlink."""
    log = mavutil.mavlink_connection(str(path))
    frames, last_t, kinds = 0, 0.0, set()
    while (msg := log.recv_match()) is not None:
        frames += 1
        last_t = msg._timestamp
        kinds.add(msg.get_type())
    log.close()
    return frames, last_t, kinds


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_tlog_survives_the_signal(tmp_path, sig):
    """Readable after any signal; at most 0.5 s missing after SIGKILL."""
    tlog = tmp_path / "vehicle.tlog"
    with sitl_client("--tlog", str(tlog)) as c:
        for seq in range(50):  # 1 s of traffic both ways
            c.send(Ping(time_usec=seq, seq=seq, target_system=0, target_component=0))
            c.pump(0.02)
        signalled = time.time()
        c.process.send_signal(sig)
        code = c.process.wait(timeout=5)
        log = c.log()
    frames, last_t, kinds = read_tlog(tlog)
    lost_s = signalled - last_t
    print(f"{sig.name}: exit {code}, {frames} frames, last record {lost_s:.3f} s "
          "before the signal")  # fmt: skip
    assert {"HEARTBEAT", "PING", "ODOMETRY", "ATTITUDE_QUATERNION"} <= kinds
    assert frames > 150
    if sig == signal.SIGKILL:
        assert code == -signal.SIGKILL
        assert lost_s <= MAX_LOST_S
    else:
        assert code == 0
        assert "rejected: nothing" in log  # the exit summary
        assert lost_s <= 0.05  # everything up to the signal is in the file
