"""Benchmark: flying a swarm on 2 cores, setpoint rate and tick cost.

Flies the shipped swap4 (four vehicles) with `offboard.swarm.runner` (one
runner process per vehicle) against the fleet SITL (``sitl --vehicles 4``)
at each ``--speed``, and a single-vehicle peer flight (Table 4.2, the
ordinary runner against the ordinary SITL) at the same speed in the same
process. Printed per speed: achieved setpoints/s per vehicle, median tick
cost (wall ms of CPU-bound work per setpoint), its ratio to the peer's,
the closest approach flown, tracking RMS/max and the wall time.

    flock /tmp/sitl-flight.lock python tools/bench_swarm_fly.py [--speeds 1 2]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from offboard.demo.sitl_process import running_sitl, stop_sitl
from offboard.demo.swarm import start_fleet
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner
from offboard.flight.summary import FlightSummary
from offboard.mission.swarm_file import load_swarm
from offboard.swarm.runner import SwarmConfig, SwarmFlight
from offboard.swarm.summary import SwarmSummary


def peer(speed: float) -> FlightSummary:
    """One vehicle, Table 4.2: the runner's summary."""
    r = Runner(FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0"))
    s = r.mission.start_position
    link = f"udpout:127.0.0.1:{r.link.local_address[1]}"
    with running_sitl([link], [(s[0], s[1], 0.0)], speed=speed):
        return r.run()


def swarm(speed: float) -> tuple[SwarmSummary, float]:
    """swap4 in the fleet SITL: the swarm summary and the wall time, s."""
    m = load_swarm("swap4").size
    flight = SwarmFlight(SwarmConfig("swap4", ("udpin:127.0.0.1:0",) * m))
    with tempfile.TemporaryDirectory() as tmp:
        started = time.monotonic()
        sitl = start_fleet(flight, speed, Path(tmp) / "sitl.log")
        try:
            summary = flight.run()
        finally:
            stop_sitl(sitl)
    return summary, time.monotonic() - started


def main() -> None:
    """Fly and print."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--speeds", type=float, nargs="+", default=[1.0, 2.0])
    args = p.parse_args()
    for speed in args.speeds:
        one = peer(speed).to_json()
        summary, wall = swarm(speed)
        s = summary.to_json()
        peer_ms = one["loop"]["tick_cost_median_ms"]
        costs = list(s["tick_cost_median_ms"].values())
        rates = ", ".join(f"{n} {r:.1f}" for n, r in s["rate_hz"].items())
        print(f"speed {speed:g}x: swarm {s['outcome']} {s['reason']}".rstrip())
        print(f"  setpoints/s     {rates} (peer {one['loop']['rate_hz']:.1f})")
        print(
            f"  tick cost       median {statistics.median(costs):.3f} ms, "
            f"peer {peer_ms:.3f} ms, ratio {statistics.median(costs) / peer_ms:.2f}"
        )
        print(
            f"  separation      flown {s['min_separation_flown_m']:.3f} m, planned "
            f"{s['planner']['min_separation_planned_m']:.3f} m, required "
            f"{s['min_separation_required_m']:.3f} m"
        )
        rms = ", ".join(f"{v:.4f}" for v in s["tracking_rms_m"].values())
        worst = ", ".join(f"{v:.4f}" for v in s["tracking_max_m"].values())
        print(f"  tracking        rms {rms} m; max {worst} m")
        print(
            f"  start skew      {s['separation']['mission_start_skew_s'] * 1e3:.1f} ms"
            f" (vehicle), wall {wall:.1f} s"
        )


if __name__ == "__main__":
    main()
