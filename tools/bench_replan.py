"""Benchmark: in-flight replanning latency and fuel on the thesis missions.

Each thesis mission (Tables 4.2, 4.3) is planned on N = 30 and N = 50 steps
and flown by the real runner with ``--replan 20`` against a real SITL
process over UDP on 127.0.0.1 (cf1-2014, 1 mm mocap noise, at
``--speed``; 1 = real time, where vehicle and wall latencies agree), once
with the Clarabel SOCP backend and once with the warm-started QP backend
(qpsolvers + OSQP). Printed per flight: replans accepted and rejected,
the latency of every replan attempt (median, p99, max, in wall ms: the
runner measures on the vehicle clock, divided here by the speed-up), the
misses of the 50 ms deadline (vehicle time), the setpoint rate and worst
lateness, the replans whose shape was prepared ahead (``prep``, of all
attempts; the others built their structure in flight), and the fuel of
the accepted replans against Clarabel's optimum of the same remaining
missions, re-solved afterwards in this process.

    python tools/bench_replan.py [--speed 1] [--missions table_4_2 table_4_3]
                                 [--steps 30 50] [--backends clarabel qpsolvers]
                                 [--cores split|shared]

``--cores split`` (the default on two or more cores): the SITL on the last
core, this process on the others, as a vehicle's firmware runs on its own
processor and not on the guidance computer's; ``shared``: both wherever
the scheduler puts them (the emulator then takes its share of the
guidance's cores, which no real vehicle does).

Targets: p99 <= 25 ms, zero missed deadlines at 20 Hz (the planner's issue
asks p99 <= 5 ms at N = 50).

First, without a SITL (``--offline-runs``, 0 to skip): the replanner's solve
path alone, in this process, at N = 50 on each mission: a `Replanner` is
driven through the mission at 20 Hz from the current plan's own state plus
1 mm / 1 mm/s noise (as a tracked flight sees it), once with the planner's
kept structures and solvers (``kept``), once also preparing the next
replan after each one (``prepared``, untimed: what the runner does on its
idle ticks, `Replanner.prepare`) and once with the structures dropped
before every replan (``cold``: each replan builds and sets up its program
afresh, as before the cache), round-robin, the cache emptied before each
pass; median, p99 and max in ms.
In flight the latency also holds the runner's other threads (the GIL is
switched every 5 ms), so the flown figures are higher.
"""

from __future__ import annotations

import argparse
import gc
import os
import re
import tempfile
import time
from pathlib import Path

import numpy as np

from offboard.demo.sitl_process import running_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner
from offboard.mission.file import load_mission, resolve_mission
from offboard.planning import InfeasibleMission, SolverFailed, plan
from offboard.planning.solve.parametric import PROGRAMS
from offboard.replanning import ReplanSettings
from offboard.replanning.replanner import Replanner


def mission_on(name: str, steps: int, folder: Path) -> Path:
    """A copy of the shipped mission ``name`` planned on ``steps`` intervals."""
    text = resolve_mission(name).read_text()
    text, n = re.subn(r"(?m)^steps\s*=\s*\d+", f"steps = {steps}", text)
    if n != 1:
        raise SystemExit(f"{name}: expected one 'steps =' line")
    path = folder / f"{name}_n{steps}.toml"
    path.write_text(text.replace(f'name = "{name}"', f'name = "{name}_n{steps}"'))
    return path


def _pin(pid: int, cpus: set[int]) -> None:
    """Every thread of process ``pid`` on ``cpus`` (Linux affinity is per thread)."""
    for tid in os.listdir(f"/proc/{pid}/task"):
        os.sched_setaffinity(int(tid), cpus)


def split_cores(sitl_pid: int) -> None:
    """The SITL on the last core, this process on the others (one core: both)."""
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) > 1:
        _pin(sitl_pid, {cpus[-1]})
        _pin(os.getpid(), set(cpus[:-1]))


def fly(
    mission: Path, backend: str, speed: float, cores: str = "split"
) -> tuple[Runner, dict]:
    """One flight with replanning at 20 Hz; the runner after it and its summary.

    Each flight starts on an empty cache of structures, as a new runner
    process does (the offline passes and earlier flights leave theirs).
    """
    PROGRAMS.clear()
    gc.collect()
    settings = ReplanSettings(backend=backend, qp_solver="osqp")
    runner = Runner(FlyConfig(mission=str(mission), connect="udpin:127.0.0.1:0",
                              replan=settings))  # fmt: skip
    link = f"udpout:127.0.0.1:{runner.link.local_address[1]}"
    start = runner.mission.start_position
    mine = os.sched_getaffinity(0)
    with running_sitl([link], [(start[0], start[1], 0.0)], speed=speed,
                      extra=("--mocap-noise", "0.001")) as sitl:  # fmt: skip
        try:
            if cores == "split":
                split_cores(sitl.pid)
            summary = runner.run()
        finally:
            _pin(os.getpid(), mine)
    return runner, summary.to_json()


def fuel_vs_clarabel(runner: Runner, samples: int = 40) -> float:
    """Median fuel of accepted replans over Clarabel's, same remaining missions."""
    assert runner.replanning is not None
    accepted = [r for r in runner.replanning.results if r.accepted]
    ratios = []
    for r in accepted[:: max(1, len(accepted) // samples)]:
        try:
            reference = plan(r.remaining.mission)
        except (InfeasibleMission, SolverFailed):
            continue
        ratios.append(r.plan.fuel / reference.fuel)
    return float(np.median(ratios)) if ratios else float("nan")


def offline_latencies(name: str, steps: int, mode: str, seed: int) -> np.ndarray:
    """Replan latencies (ms) of one pass through mission ``name`` at 20 Hz.

    ``mode``: "kept" (the planner's cache as it comes), "prepared" (also
    `Replanner.prepare` for the next switch after each replan, untimed, as
    the runner does on its idle ticks) or "cold" (the cache dropped before
    each replan).
    """
    m = load_mission(name).with_steps(steps)
    first = plan(m)
    r = Replanner(m, first, ReplanSettings(), time.perf_counter)
    rng = np.random.default_rng(seed)
    t = 0.0
    while r.active(t + r.settings.period_s):
        t += r.settings.period_s
        switch = r.switch_time(t + 0.005)
        p, v, _ = r.reference(switch)
        if mode == "cold":
            PROGRAMS.clear()
        gc.collect()
        r.replan(switch, p + rng.normal(0, 1e-3, 3), v + rng.normal(0, 1e-3, 3),
                 deadline_s=1.0)  # fmt: skip
        if mode == "prepared":
            r.prepare(r.switch_time(t + r.settings.period_s + 0.005))
    return 1e3 * np.asarray(r.latencies_s)


MODES = ("kept", "prepared", "cold")


def offline(missions: list[str], steps: int, runs: int) -> None:
    """Print the solve path's replan latency per mode (`MODES`), per mission."""
    print(f"replan solve path without a SITL, N = {steps}, {runs} passes each "
          f"({', '.join(MODES)} round-robin, the cache emptied before each "
          "pass), wall ms")  # fmt: skip
    print(f"{'mission':10s} {'mode':8s} {'n':>4s} {'med':>6s} {'p99':>6s} {'max':>6s}")
    for name in missions:
        lat: dict[str, list[np.ndarray]] = {mode: [] for mode in MODES}
        offline_latencies(name, steps, "kept", 0)  # warm-up
        for k in range(runs):
            shift = k % len(MODES)
            for mode in MODES[shift:] + MODES[:shift]:
                PROGRAMS.clear()
                lat[mode].append(offline_latencies(name, steps, mode, k))
        for mode, parts in lat.items():
            a = np.concatenate(parts)
            p99 = np.percentile(a, 99)
            print(f"{name:10s} {mode:8s} {len(a):4d} {np.median(a):6.2f} "
                  f"{p99:6.2f} {a.max():6.2f}", flush=True)  # fmt: skip


def main() -> None:
    """Fly every combination and print one line each."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--speed", type=float, default=1.0)
    parser.add_argument("--missions", nargs="+", default=["table_4_2", "table_4_3"])
    parser.add_argument("--steps", nargs="+", type=int, default=[30, 50])
    parser.add_argument("--backends", nargs="+", default=["clarabel", "qpsolvers"])
    parser.add_argument("--offline-runs", type=int, default=10)
    parser.add_argument("--no-flights", action="store_true")
    parser.add_argument("--cores", choices=("split", "shared"), default="split")
    args = parser.parse_args()
    if args.offline_runs > 0:
        offline(args.missions, 50, args.offline_runs)
    if args.no_flights:
        return
    cpus = sorted(os.sched_getaffinity(0))
    where = ("SITL on the last core, guidance on the others" if args.cores == "split"
             and len(cpus) > 1 else "cores shared")  # fmt: skip
    print(f"replanning at 20 Hz (deadline 50 ms), SITL cf1-2014 at {args.speed:g}x, "
          f"{where} ({len(cpus)} cores), latencies in wall ms")  # fmt: skip
    print(f"{'mission':10s} {'N':>3s} {'backend':14s} {'outcome':10s} {'acc':>4s} "
          f"{'rejected':24s} {'med':>6s} {'p99':>6s} {'max':>6s} {'miss':>4s} "
          f"{'Hz':>5s} {'late':>5s} {'fuel/clar':>9s} {'prep':>7s}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.missions:
            for steps in args.steps:
                path = mission_on(name, steps, Path(tmp))
                for backend in args.backends:
                    runner, s = fly(path, backend, args.speed, args.cores)
                    r = s.get("replan") or {}
                    lat = np.asarray(runner.replanning.replanner.latencies_s)
                    wall = 1e3 * lat / args.speed
                    rejected = {k: v for k, v in r.get("rejected", {}).items() if v}
                    label = "clarabel" if backend == "clarabel" else "qpsolvers:osqp"
                    ratio = 1.0 if backend == "clarabel" else fuel_vs_clarabel(runner)
                    loop = s["loop"]
                    print(f"{name:10s} {steps:3d} {label:14s} {s['outcome']:10s} "
                          f"{r.get('accepted', 0):4d} {str(rejected):24s} "
                          f"{np.median(wall):6.1f} {np.percentile(wall, 99):6.1f} "
                          f"{wall.max():6.1f} {r.get('deadline_misses', 0):4d} "
                          f"{loop.get('rate_hz', float('nan')):5.1f} "
                          f"{loop.get('late_max_ms', float('nan')):5.0f} "
                          f"{ratio:9.4f} "
                          f"{r.get('prepared', 0):3d}/{r.get('attempts', 0):<3d}",
                          flush=True)  # fmt: skip
    print("targets: p99 <= 25 ms, zero missed deadlines at 20 Hz")


if __name__ == "__main__":
    main()
