"""Benchmark: cflib against the emulator's CRTP port, and MAVLink in the same process.

Against one CRTP-only SITL (``sitl --link none --crtp``, real time):

- **connect**: ``SyncCrazyflie.open_link`` (the log and parameter TOCs read)
  and ``wait_for_params`` (every parameter read), wall ms, median and max
  over ``--connects`` connects, without a TOC cache and with one (cflib's
  ``rw_cache``: a real lab's second connect);
- **log rate**: a 100 Hz log block of six floats (``stateEstimate.*``),
  samples per second received over ``--seconds``;
- **setpoint cost**: the wall cost of one ``commander.send_setpoint``
  (cflib: pack, lock, queue, the UDP driver's send) against one
  SET_ATTITUDE_TARGET encoded and sent on a ``protocol.link.UdpLink``
  (to a socket that drops it), median and p99 in µs, and their ratio.

    python tools/bench_crtp.py [--connects 10] [--seconds 3]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import tempfile
import time

import cflib.crtp
import numpy as np
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from crtp_harness import crtp_sitl

from offboard.flight.link.crtp_link import quiet_cflib
from offboard.flight.link.vehicle_link import OWN_COMPID, OWN_SYSID
from protocol.codec import Codec
from protocol.enums import MavComponent
from protocol.link import UdpLink
from protocol.messages import SetAttitudeTarget


def connects(uri: str, n: int, cache: str | None) -> tuple[list[float], list[float]]:
    """Wall ms to ``open_link`` and to every parameter read, ``n`` times."""
    toc, params = [], []
    for _ in range(n):
        scf = SyncCrazyflie(uri, cf=Crazyflie(rw_cache=cache))
        t0 = time.perf_counter()
        scf.open_link()
        toc.append(1e3 * (time.perf_counter() - t0))
        scf.wait_for_params()
        params.append(1e3 * (time.perf_counter() - t0))
        scf.close_link()
    return toc, params


def log_rate(uri: str, seconds: float) -> float:
    """Samples per wall second of a 10 ms block of six floats."""
    stamps: list[float] = []
    scf = SyncCrazyflie(uri, cf=Crazyflie())
    scf.open_link()
    try:
        lc = LogConfig("bench", period_in_ms=10)
        for axis in ("x", "y", "z", "vx", "vy", "vz"):
            lc.add_variable(f"stateEstimate.{axis}", "float")
        lc.data_received_cb.add_callback(lambda ts, d, c: stamps.append(ts))
        scf.cf.log.add_config(lc)
        lc.start()
        time.sleep(seconds)
        lc.stop()
    finally:
        scf.close_link()
    return (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-3)


def setpoint_costs(uri: str, n: int = 3000) -> tuple[list[float], list[float]]:
    """Wall µs per setpoint sent: cflib's send_setpoint, and a MAVLink frame."""
    crtp = []
    scf = SyncCrazyflie(uri, cf=Crazyflie())
    scf.open_link()
    try:
        scf.cf.commander.send_setpoint(0.0, 0.0, 0.0, 0)  # the unlock
        for k in range(n):
            t0 = time.perf_counter()
            scf.cf.commander.send_setpoint(1.0, -2.0, 0.5, 30000 + k % 100)
            crtp.append(1e6 * (time.perf_counter() - t0))
            time.sleep(0.001)
        scf.cf.commander.send_setpoint(0.0, 0.0, 0.0, 0)
    finally:
        scf.close_link()
    mav = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sink:
        sink.bind(("127.0.0.1", 0))
        port = sink.getsockname()[1]
        with UdpLink(f"udpout:127.0.0.1:{port}", Codec(OWN_SYSID, OWN_COMPID)) as link:
            for k in range(n):
                t0 = time.perf_counter()
                link.send(SetAttitudeTarget(
                    time_boot_ms=k * 10, target_system=1,
                    target_component=MavComponent.AUTOPILOT, type_mask=7,
                    q_ned_frd=(1.0, 0.0, 0.0, 0.0), thrust=0.5,
                ))  # fmt: skip
                mav.append(1e6 * (time.perf_counter() - t0))
                if k % 100 == 0:
                    sink.setblocking(False)
                    try:
                        while sink.recv(4096):
                            pass
                    except BlockingIOError:
                        pass
    return crtp, mav


def _ms(xs: list[float]) -> str:
    return f"median {statistics.median(xs):6.1f}, max {max(xs):6.1f}"


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--connects", type=int, default=10)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    quiet_cflib()
    cflib.crtp.init_drivers()
    with crtp_sitl((0.0, 0.0, 0.0), speed=1.0) as (_, port):
        uri = f"udp://127.0.0.1:{port}"
        toc, params = connects(uri, args.connects, None)
        print(f"connect, no TOC cache ({args.connects}x): open_link {_ms(toc)} ms; "
              f"all parameters {_ms(params)} ms")  # fmt: skip
        with tempfile.TemporaryDirectory() as cache:
            connects(uri, 1, cache)  # fill it
            toc, params = connects(uri, args.connects, cache)
        print(f"connect, TOC cache    ({args.connects}x): open_link {_ms(toc)} ms; "
              f"all parameters {_ms(params)} ms")  # fmt: skip
        rate = log_rate(uri, args.seconds)
        print(f"log: a 10 ms block of 6 floats: {rate:.1f} samples/s "
              f"(over {args.seconds:g} s, real time)")  # fmt: skip
        crtp, mav = setpoint_costs(uri)
    c, m = statistics.median(crtp), statistics.median(mav)
    print(f"setpoint send: cflib send_setpoint median {c:.1f} µs, p99 "
          f"{np.percentile(crtp, 99):.1f} µs; MAVLink SET_ATTITUDE_TARGET encode "
          f"+ send median {m:.1f} µs, p99 {np.percentile(mav, 99):.1f} µs; "
          f"ratio {c / m:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
