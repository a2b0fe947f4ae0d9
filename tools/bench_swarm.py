"""Benchmark joint swarm planning (SCP) on the swap mission generalised to M.

M vehicles start evenly on a circle (radius ``--radius``, hover altitude
1 m) and each flies to the antipodal point, so every path crosses the
middle at the same time: the hardest case for the separation. Vehicle,
room height and separation are those of ``offboard/mission/shipped/swap4.toml``;
tf grows with the circle (``--tf``) and N = ``--steps`` (40).

For each M in ``--sizes`` and each method ("stacked", "prioritized"),
``plan_swarm`` runs ``--repeats`` times (after one untimed warm-up, the two
methods alternating, ``gc.collect()`` before each timed call) and the
script prints the median wall time, the SCP iterations, whether it
converged, the fuel sum and the worst separation in continuous time, and
the ratio of the stacked to the prioritized time (peer run in the same
process). It always exits 0 (a benchmark, not a test).

Usage::

    python tools/bench_swarm.py [--sizes 2 4 8 16] [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import statistics
import time

import numpy as np

from offboard.mission.swarm import Swarm
from offboard.mission.swarm_file import load_swarm
from offboard.planning import PlanningError
from offboard.planning.nonconvex.swarm import METHODS, plan_swarm


def circle_swap(size: int, radius: float, tf: float, steps: int) -> Swarm:
    """``size`` vehicles on a circle, each flying to the antipodal point."""
    base = load_swarm("swap4")
    m0 = base.missions[0]
    half = max(float(m0.room_upper[0]), radius + 0.5)  # the room holds the circle
    lower = np.array([-half, -half, m0.room_lower[2]])
    upper = np.array([half, half, m0.room_upper[2]])
    missions, names = [], []
    for i in range(size):
        angle = 2 * math.pi * i / size + math.pi / 4
        start = np.array([radius * math.cos(angle), radius * math.sin(angle), 1.0])
        final = np.array([-start[0], -start[1], 1.0])
        missions.append(
            dataclasses.replace(
                m0, name=f"circle{size}/cf{i + 1}", tf=tf, steps=steps,
                start_position=start, final_position=final,
                room_lower=lower, room_upper=upper,
            )
        )  # fmt: skip
        names.append(f"cf{i + 1}")
    return Swarm(f"circle{size}", tuple(missions), tuple(names), base.min_separation_m)


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2, 4, 8, 16])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--radius", type=float, default=2.0, help="m")
    ap.add_argument("--tf", type=float, default=8.0, help="s")
    ap.add_argument("--steps", type=int, default=40)
    args = ap.parse_args()
    print(
        f"swap on a circle: radius {args.radius} m, tf {args.tf} s, "
        f"N = {args.steps}, median of {args.repeats}"
    )
    print(
        f"{'M':>3} {'method':>12} {'median s':>9} {'iters':>6} {'conv':>5} "
        f"{'fuel m/s':>10} {'min sep m':>9} {'req m':>6}"
    )
    for size in args.sizes:
        swarm = circle_swap(size, args.radius, args.tf, args.steps)
        times: dict[str, list[float]] = {m: [] for m in METHODS}
        last, failed = {}, {}
        for m in METHODS:
            try:
                plan_swarm(swarm, method=m)  # warm-up
            except PlanningError as exc:
                failed[m] = str(exc)
        ok = [m for m in METHODS if m not in failed]
        for rep in range(args.repeats):
            for m in ok if rep % 2 == 0 else ok[::-1]:
                gc.collect()
                t0 = time.perf_counter()
                last[m] = plan_swarm(swarm, method=m)
                times[m].append(time.perf_counter() - t0)
        for m in METHODS:
            if m in failed:
                print(f"{size:>3} {m:>12} failed: {failed[m][:90]}")
                continue
            r = last[m]
            print(
                f"{size:>3} {m:>12} {statistics.median(times[m]):9.3f} "
                f"{r.iterations:6d} {'yes' if r.converged else 'no':>5} "
                f"{r.fuel:10.3f} {r.min_separation_m:9.4f} "
                f"{swarm.min_separation_m:6.2f}"
            )
        if failed:
            continue
        ratio = statistics.median(times["stacked"]) / statistics.median(
            times["prioritized"]
        )
        fuel = last["stacked"].fuel / last["prioritized"].fuel - 1
        print(
            f"{'':>3} stacked/prioritized time x{ratio:.2f}, fuel {100 * fuel:+.4f} %"
        )


if __name__ == "__main__":
    main()
