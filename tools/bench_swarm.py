"""Benchmark joint swarm planning on the swap mission generalised to M vehicles.

M vehicles start evenly on a circle (hover altitude 1 m) and each flies to
the antipodal point, so every path crosses the middle at the same time:
the hardest case for the separation. Vehicle, room height and separation
are those of ``offboard/mission/shipped/swap4.toml``; N = ``--steps`` (40).
The circle's radius is ``--radius`` (2 m) or, for large M, what puts the
starts 1.5 separations apart (5.3 m at M = 49), with tf ``--tf`` (8 s)
scaled with it (the same speeds) and the room 0.5 m beyond the circle.

For each M in ``--sizes`` every method of ``--methods`` plans the swarm
(``plan_swarm``; "decomposed" with its default executor, a process pool
from 8 vehicles on a multi-core machine, and "decomposed/inline" in this
thread). The methods run in this process, alternating, after one untimed
warm-up of each, ``gc.collect()`` before each timed call, ``--repeats``
times: the script prints the median wall time, the SCP iterations,
whether it converged, the fuel sum and the worst separation in continuous
time (exact), and the ratio of each method's time to the first's (a peer
run in the same process). A method whose warm-up takes longer than
``--once-after`` s (10) is not repeated (the warm-up is its timed run);
above ``--inline-max`` vehicles the older methods ("stacked",
"prioritized") run once in a child process stopped after ``--cap`` s (a
plan cannot be interrupted in this one), printed as "> cap". It always
exits 0 (a benchmark, not a test).

Usage::

    python tools/bench_swarm.py [--sizes 8 16 49] [--repeats 3] [--cap 120]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import multiprocessing
import statistics
import time

import numpy as np

from offboard.mission.swarm import Swarm
from offboard.mission.swarm_file import load_swarm
from offboard.planning import PlanningError
from offboard.planning.nonconvex.swarm import SwarmPlan, plan_swarm

METHODS = ("decomposed", "decomposed/inline", "stacked", "prioritized")
"""What can be compared: the plan_swarm methods; "/inline" runs the
decomposed subproblems in this thread."""
OLD = ("stacked", "prioritized")
"""The methods that do not scale (capped in a child above --inline-max)."""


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


def swarm_for(size: int, args: argparse.Namespace) -> Swarm:
    """The circle swap of ``size`` vehicles (radius and tf scaled, module doc)."""
    d = load_swarm("swap4").min_separation_m
    radius = max(args.radius, 1.5 * d * size / (2 * math.pi))
    return circle_swap(size, radius, args.tf * radius / args.radius, args.steps)


def run(swarm: Swarm, method: str) -> SwarmPlan:
    """One plan with ``method`` (see `METHODS`)."""
    if method == "decomposed/inline":
        return plan_swarm(swarm, method="decomposed", executor="inline")
    return plan_swarm(swarm, method=method)


@dataclasses.dataclass
class Row:
    """What one method did on one swarm."""

    times: list[float]
    plan: SwarmPlan | None = None
    failed: str = ""


def _child(swarm: Swarm, method: str, out) -> None:  # noqa: ANN001
    try:
        t0 = time.perf_counter()
        p = run(swarm, method)
        out.send((time.perf_counter() - t0, p.iterations, p.converged, p.fuel,
                  p.min_separation_m, ""))  # fmt: skip
    except PlanningError as exc:
        out.send((0.0, 0, False, 0.0, 0.0, str(exc)))


def capped(swarm: Swarm, method: str, cap: float) -> str:
    """One run of ``method`` in a child process, stopped after ``cap`` s."""
    ctx = multiprocessing.get_context("fork")
    here, there = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_child, args=(swarm, method, there))
    child.start()
    done = here.poll(cap)
    if not done:
        child.terminate()
        child.join()
        return f"> {cap:.0f} s (stopped; in a child process)"
    t, it, conv, fuel, sep, err = here.recv()
    child.join()
    if err:
        return f"failed: {err[:80]}"
    return (f"{t:9.3f} {it:6d} {'yes' if conv else 'no':>5} {fuel:12.3f} "
            f"{sep:9.4f}  (one run, in a child process)")  # fmt: skip


def measure(swarm: Swarm, methods: list[str], args: argparse.Namespace) -> dict:
    """Rows of the methods run in this process (warm-up, alternating repeats)."""
    rows = {m: Row([]) for m in methods}
    for m in methods:
        try:
            t0 = time.perf_counter()
            rows[m].plan = run(swarm, m)  # warm-up
            if time.perf_counter() - t0 > args.once_after:  # too slow to repeat
                rows[m].times.append(time.perf_counter() - t0)
        except PlanningError as exc:
            rows[m].failed = str(exc)
    live = [m for m in methods if not rows[m].failed and not rows[m].times]
    for rep in range(args.repeats):
        for m in live if rep % 2 == 0 else live[::-1]:
            gc.collect()
            t0 = time.perf_counter()
            rows[m].plan = run(swarm, m)
            rows[m].times.append(time.perf_counter() - t0)
    return rows


def main() -> None:
    """Run the benchmark and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[8, 16, 49])
    ap.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--radius", type=float, default=2.0, help="m (smallest)")
    ap.add_argument("--tf", type=float, default=8.0, help="s at --radius")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--cap", type=float, default=120.0, help="s per run at most")
    ap.add_argument("--once-after", type=float, default=10.0, metavar="S",
                    help="a warm-up longer than this is the one timed run")  # fmt: skip
    ap.add_argument("--inline-max", type=int, default=16, metavar="M")
    args = ap.parse_args()
    print(
        f"swap on a circle: N = {args.steps}, median of {args.repeats} "
        f"(after a warm-up), {multiprocessing.cpu_count()} cores"
    )
    print(
        f"{'M':>3} {'method':>18} {'median s':>9} {'iters':>6} {'conv':>5} "
        f"{'fuel m/s':>12} {'min sep m':>9} {'req m':>6} {'x first':>8}"
    )
    for size in args.sizes:
        swarm = swarm_for(size, args)
        here = [m for m in args.methods if size <= args.inline_max or m not in OLD]
        rows = measure(swarm, here, args)
        first = statistics.median(rows[here[0]].times) if rows[here[0]].times else 0
        for m in args.methods:
            if m not in here:
                print(f"{size:>3} {m:>18} {capped(swarm, m, args.cap)}")
                continue
            r = rows[m]
            if r.failed:
                print(f"{size:>3} {m:>18} failed: {r.failed[:90]}")
                continue
            p, t = r.plan, statistics.median(r.times)
            ratio = f"x{t / first:.2f}" if first else ""
            print(
                f"{size:>3} {m:>18} {t:9.3f} {p.iterations:6d} "
                f"{'yes' if p.converged else 'no':>5} {p.fuel:12.3f} "
                f"{p.min_separation_m:9.4f} {swarm.min_separation_m:6.2f} {ratio:>8}"
                + (f"  ({p.executor}, {p.workers} workers)" if p.executor else "")
            )


if __name__ == "__main__":
    main()
