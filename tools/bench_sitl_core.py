"""Benchmark the SITL vehicle core: real-time factor of `Vehicle.step` at hover.

What is measured, for each profile (``--profiles``, default all shipped):
a vehicle hovering at 1 m (thrust lock released, motors at the hover
thrust) with the full firmware running (sensors and gyro low-pass,
commander and supervisor, angle and rate PIDs, mixer, thrust map) and the
1 kHz physics, fed a legacy setpoint every 10 ms (100 Hz, a typical link
rate) with a small roll/pitch/yaw-rate wobble so that every path does
work. One timed run is ``--seconds`` of vehicle time, in 10 ms chunks
(``Vehicle.step(10)`` after each ``set_setpoint``).

Method: one untimed warm-up run per profile; then ``--repeats`` timed
runs, ``gc.collect()`` before each, ``time.perf_counter()`` around the run
alone. Reported: the median (and min/max) time per 1 ms tick and the
real-time factor = simulated ticks per wall second / 1000. The targets
(<= 30 µs per tick, >= 20x real time) are printed with PASS/MISS; the
script always exits 0 (a benchmark, not a test).

Usage::

    python tools/bench_sitl_core.py [--profiles cf21 cf1-2014] [--seconds 5]
        [--repeats 7]
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import sys
import time

from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.thrust_map import hover_command, thrust_function
from sitl.profile import load_profile, profile_names
from sitl.vehicle import Vehicle

TARGET_TICK_US = 30.0
"""Largest acceptable time per 1 ms tick (physics + controller + mixer), µs."""
TARGET_RTF = 20.0
"""Smallest acceptable real-time factor."""


def hovering_vehicle(name: str) -> tuple[Vehicle, int]:
    """A vehicle of profile ``name`` hovering at 1 m, and its hover command."""
    profile = load_profile(name)
    u = round(hover_command(profile))
    vehicle = Vehicle(profile, (0.0, 0.0, 1.0))
    thrust = thrust_function(profile.thrust_map)(u)
    vehicle.set_state((0.0, 0.0, 1.0), motor_thrusts_n=[thrust] * 4)
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))  # release the lock
    return vehicle, u


def run_once(name: str, seconds: float) -> float:
    """Wall time of ``seconds`` of hover on a fresh vehicle, s."""
    vehicle, u = hovering_vehicle(name)
    chunks = round(seconds * 100)
    setpoints = [
        LegacySetpoint(
            math.sin(0.05 * k), math.cos(0.05 * k), 5.0 * math.sin(0.02 * k), u
        )
        for k in range(chunks)
    ]
    gc.collect()
    start = time.perf_counter()
    for sp in setpoints:
        vehicle.set_setpoint(sp)
        vehicle.step(10)
    return time.perf_counter() - start


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line (see the module docstring)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--profiles", nargs="+", default=profile_names())
    p.add_argument("--seconds", type=float, default=5.0, help="vehicle s per run")
    p.add_argument("--repeats", type=int, default=7)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print one line per profile."""
    args = parse_args(argv)
    ticks = round(args.seconds * 1000)
    print(f"{args.seconds:g} s of vehicle time per run, {args.repeats} runs")
    print(f"{'profile':10} {'µs/tick':>8} {'min':>6} {'max':>6} {'RTF':>7}  targets")
    for name in args.profiles:
        run_once(name, min(args.seconds, 1.0))  # warm-up
        walls = [run_once(name, args.seconds) for _ in range(args.repeats)]
        per_tick = [w / ticks * 1e6 for w in walls]
        median = statistics.median(per_tick)
        rtf = 1000.0 / median
        verdict = (
            f"tick {'PASS' if median <= TARGET_TICK_US else 'MISS'} "
            f"(<= {TARGET_TICK_US:g} µs), RTF {'PASS' if rtf >= TARGET_RTF else 'MISS'}"
            f" (>= {TARGET_RTF:g}x)"
        )
        print(
            f"{name:10} {median:8.2f} {min(per_tick):6.2f} {max(per_tick):6.2f} "
            f"{rtf:6.1f}x  {verdict}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
