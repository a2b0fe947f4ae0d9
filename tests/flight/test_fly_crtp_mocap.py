"""offboard fly over CRTP in a motion-capture lab: mocap in, external position out.

The emulated Crazyflie speaks CRTP only (``sitl --link none --crtp``) and
its motion capture streams to the offboard computer on a socket of its own
(``--mocap-out``), as a lab's mocap system does. ``offboard fly --mocap``
flies on it (``--position auto`` picks mocap) and forwards every fix to
the vehicle as external position (CRTP 6:0), which the vehicle fuses into
its own estimate. Every profile; the tracking bounds of the other CRTP
flights (``test_fly_crtp.py``). A mocap stream lost in flight ends it
``estimator_stale``, as over MAVLink.
"""

import json
import select
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from crtp_harness import crtp_flight, crtp_sitl, extpos_sent, log_samples, mission_for
from ports import free_udp_port

from offboard.flight.link.crtp_telemetry import ESTIMATE_BLOCK, LOG_BLOCKS
from protocol.crtp.packet_log import SENT, read_packet_log
from protocol.crtp.ports import Port

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]
PROFILES = ["cf1-2014", "cf21"]
XYZ = [LOG_BLOCKS[ESTIMATE_BLOCK].index(f"stateEstimate.{a}") for a in "xyz"]


@pytest.mark.parametrize("profile", PROFILES)
def test_table_4_2_over_crtp_on_mocap_forwarded_as_external_position(tmp_path, profile):
    mission = mission_for("table_4_2", profile, tmp_path)
    crtplog, mocap_port = tmp_path / "f.crtplog", free_udp_port()
    mocap_out = ("--mocap-out", f"udpout:127.0.0.1:{mocap_port}")
    with crtp_sitl((-1.0, -1.0, 0.0), profile, extra=mocap_out) as (_, port):
        fly = subprocess.run(
            [sys.executable, "-m", "offboard", "fly", mission, "--connect",
             f"udp://127.0.0.1:{port}", "--mocap", f"udpin:127.0.0.1:{mocap_port}",
             "--profile", profile, "--tlog", str(crtplog), "--json"],
            capture_output=True, text=True, timeout=90,
        )  # fmt: skip
    assert fly.returncode == 0, fly.stderr[-2000:]
    summary = json.loads(fly.stdout)
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["link"] == "crtp"
    assert summary["position_source"] == "mocap"  # --position auto took it
    assert "ODOMETRY/MOCAP" in fly.stderr
    assert summary["final_error_m"] < 0.05
    assert summary["tracking_rms_m"] < 0.03
    assert summary["tracking_max_m"] < 0.06
    assert abs(summary["fuel_used"] / summary["fuel_planned"] - 1) < 0.1
    # 100 Hz, within 15 %: a 3 ms stall of a loaded 2-core machine costs a tick
    assert summary["loop"]["rate_hz"] == pytest.approx(100, rel=0.15)
    assert "sent to the vehicle as external position" in fly.stderr
    packets = read_packet_log(crtplog)
    xyz, rate, malformed = extpos_sent(packets)
    assert malformed == 0
    assert rate == pytest.approx(100, rel=0.15)  # the mocap's rate, vehicle s
    assert len(xyz) >= 0.95 * 100 * summary["flight_time_s"]
    # what was sent is where the vehicle flew: its own (fused) estimate agrees
    received = [p.data for p in packets if p.direction == 0]
    estimate = np.array([[s.values[k] for k in XYZ]
                         for s in log_samples(received, 1)])  # fmt: skip
    assert np.ptp(xyz[:, 2]) > 0.5  # it flew (table 4.2 climbs)
    lo, hi = estimate.min(axis=0) - 0.05, estimate.max(axis=0) + 0.05
    assert ((xyz >= lo) & (xyz <= hi)).all()
    print(f"{profile} over CRTP on mocap: rms "
          f"{1e3 * summary['tracking_rms_m']:.1f} mm, max "
          f"{1e3 * summary['tracking_max_m']:.1f} mm, {len(xyz)} extpos at "
          f"{rate:.1f}/s")  # fmt: skip


class MocapCut:
    """Passes the emulator's mocap datagrams on to the runner until `cut`."""

    def __init__(self, runner_port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self._runner = ("127.0.0.1", runner_port)
        self.cut_at: float | None = None
        self.dropped = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.05)[0]:
                continue
            data = self.sock.recv(2048)
            if self.cut_at is None:
                self.sock.sendto(data, self._runner)
            else:
                self.dropped += 1

    def cut(self) -> None:
        """From now on nothing gets through (the cameras lose the markers)."""
        self.cut_at = time.time()

    def close(self) -> None:
        """Stop the thread, close the socket."""
        self._stop.set()
        self._thread.join(timeout=2)
        self.sock.close()


@pytest.mark.parametrize("profile", PROFILES)
def test_mocap_lost_in_flight_is_estimator_stale_and_nothing_more_is_sent(
    tmp_path, profile
):
    """The mocap stream dies mid-mission, as over MAVLink: ``estimator_stale``.

    Half a second of vehicle time without a fix ends the flight (the
    runner's stale limit); the runner stops streaming (the vehicle's
    watchdog takes over) and no external position goes out after the cut.
    """
    mission = mission_for("table_4_2", profile, tmp_path)
    crtplog, runner_port = tmp_path / "f.crtplog", free_udp_port()
    cut = MocapCut(runner_port)
    try:
        with crtp_flight(mission, profile, tlog=crtplog,
                         mocap=f"udpin:127.0.0.1:{runner_port}",
                         sitl_args=("--mocap-out", f"udpout:127.0.0.1:{cut.port}"),
                         ) as flight:  # fmt: skip
            thread, out = flight.run_in_thread()
            while not any(" s mission " in line for line in flight.log):
                time.sleep(0.01)
                assert thread.is_alive(), flight.log[-5:]
            cut.cut()
            thread.join(timeout=20)
            assert not thread.is_alive()
    finally:
        cut.close()
    assert out["position_source"] == "mocap"
    assert out["outcome"] == "estimator_stale", out["reason"]
    assert out["reason"].startswith("no mocap fix for 0.5")
    assert cut.dropped > 0
    packets = read_packet_log(crtplog)
    extpos = [p for p in packets if p.direction == SENT
              and p.port == Port.LOCALIZATION]  # fmt: skip
    assert cut.cut_at is not None
    last_us = max(p.unix_time_us for p in extpos)
    assert last_us < (cut.cut_at + 0.05) * 1e6  # in flight within 50 ms: none after
    assert len(extpos) > 300  # the stream up to the cut
