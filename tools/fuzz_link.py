"""Soak: at least 100,000 hostile datagrams at both ends while a mission flies.

    python tools/fuzz_link.py [--count 100000] [--rate 5000] [--speed 1]
                              [--mission table_4_2] [--seed 1]

Starts a SITL and a real ``offboard fly`` process with a relay between them
(``tools/udp_relay.py``): the SITL sends to the relay, the relay forwards
both ways and injects hostile datagrams (``tools/hostile.py``, every kind in
equal shares) toward the runner *and* toward the SITL from the address
each of them believes is its peer, so nothing is filtered by address and
every datagram goes through the decoder and the belief checks. Injection
runs at ``--rate`` datagrams per wall second, split evenly between the two
directions, from the runner's connect until the flight ends; if the count
is not reached by then the soak reports it (and fails).

Prints the datagrams sent by kind and direction, the runner's outcome,
tracking RMS and rejections by reason, and whether both processes are
alive (the SITL still running, the runner exited 0 after completing).
Exit status 0 only if the mission completed within the tracking bound with
the count reached and both processes healthy. Wrap it in
``flock /tmp/sitl-flight.lock`` on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time

from hostile import HostileDatagrams
from ports import free_udp_port
from udp_relay import Relay

from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl

TRACKING_RMS_BOUND_M = 0.03
"""The clean flight tests' bound on the mission's tracking RMS
(tests/flight/test_fly.py)."""


def _inject(relay: Relay, rate: float, seed: int, stop_evt: threading.Event,
            counts: dict) -> tuple[HostileDatagrams, HostileDatagrams]:  # fmt: skip
    """Send hostile datagrams both ways at ``rate`` per s until ``stop_evt``."""
    to_runner = HostileDatagrams(1, seed, lambda: relay.vehicle_t)
    to_sitl = HostileDatagrams(1, seed + 1, lambda: relay.vehicle_t)
    batch = 50
    start = time.monotonic()
    sent = 0
    while not stop_evt.is_set():
        for _ in range(batch // 2):
            relay.inject(to_runner.next())
            relay.inject_to_sitl(to_sitl.next())
        sent += batch
        ahead = sent / rate - (time.monotonic() - start)
        if ahead > 0:
            time.sleep(ahead)
    counts["runner"] = to_runner.sent
    counts["sitl"] = to_sitl.sent
    return to_runner, to_sitl


def main() -> int:
    """Run the soak; exit status 0 if the mission survived it."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--count", type=int, default=100_000, help="datagrams at least")
    p.add_argument("--rate", type=float, default=5000.0, help="datagrams per s")
    p.add_argument("--speed", type=float, default=1.0, help="SITL speed-up")
    p.add_argument("--mission", default="table_4_2")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()

    runner_port = free_udp_port()
    relay = Relay(runner_port)
    fly_cmd = [sys.executable, "-m", "offboard", "fly", a.mission, "--connect",
               f"udpin:127.0.0.1:{runner_port}", "--json"]  # fmt: skip
    sitl_err = tempfile.TemporaryFile(mode="w+")
    fly = subprocess.Popen(fly_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)  # fmt: skip
    sitl = start_sitl([f"udpout:127.0.0.1:{relay.port}"], [(-1.0, -1.0, 0.0)],
                      stderr=sitl_err, stdout=None, profile=DEMO_PROFILE,
                      speed=a.speed, seed=a.seed)  # fmt: skip
    stop_evt = threading.Event()
    counts: dict = {}
    args = (relay, a.rate, a.seed, stop_evt, counts)
    injector = threading.Thread(target=_inject, args=args)
    log: list[str] = []
    t0 = time.monotonic()
    try:
        for line in fly.stderr:
            log.append(line.rstrip())
            if line.startswith("connected"):
                injector.start()
                break
        log += [line.rstrip() for line in fly.stderr]  # until the runner exits
        out, _ = fly.communicate(timeout=120)
        stop_evt.set()
        if injector.is_alive():
            injector.join(timeout=10)
        sitl_alive = sitl.poll() is None
    finally:
        stop_evt.set()
        stop_sitl(fly)
        stop_sitl(sitl)
        relay.close()
    wall = time.monotonic() - t0
    try:
        summary = json.loads(out)
    except (ValueError, TypeError):
        summary = {"outcome": "no summary", "tracking_rms_m": float("nan")}
    total = sum(sum(c.values()) for c in counts.values())
    print(f"soak: {total} hostile datagrams in {wall:.1f} s wall "
          f"({relay.injected} to the runner, {relay.injected_to_sitl} to the SITL), "
          f"{relay.forwarded} genuine forwarded")  # fmt: skip
    for side, by_kind in counts.items():
        print(f"  to the {side}: " + ", ".join(f"{k} {n}" for k, n in by_kind.items()))
    rms = summary.get("tracking_rms_m", float("nan"))
    print(f"outcome: {summary['outcome']} {summary.get('reason', '')}; tracking rms "
          f"{1e3 * rms:.1f} mm, max {1e3 * summary.get('tracking_max_m', 0):.1f} mm "
          f"(bound {1e3 * TRACKING_RMS_BOUND_M:.0f} mm)")  # fmt: skip
    print(f"runner rejections: {summary.get('rejected')}")
    sitl_err.seek(0)
    sitl_lines = [x for x in sitl_err.read().splitlines() if "rejected" in x]
    print("SITL rejections: " + (sitl_lines[-1] if sitl_lines else "(none logged)"))
    print(f"processes: SITL alive at the end: {sitl_alive}; runner exit code "
          f"{fly.returncode}")  # fmt: skip
    ok = (summary["outcome"] == "completed" and rms <= TRACKING_RMS_BOUND_M
          and total >= a.count and sitl_alive and fly.returncode == 0)  # fmt: skip
    if total < a.count:
        print(f"only {total} < {a.count} datagrams: raise --rate or lower --speed")
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
