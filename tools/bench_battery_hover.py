"""Benchmark: a 60 s hover while the cell drains from full to 3.6 V (issue 14).

The 2014 Crazyflie has no battery compensation: its thrust per command falls
as the square of the cell's voltage, about 18 % from a full cell to 3.6 V
under load. This flies a hover at 1 m for ``--hover`` s through the real
runner against a real cf1-2014 SITL (every realism effect on, 1 mm / 10 ms
mocap, the runner's thrust map 5 % off) whose cell is shrunk so that the
hover drains it from full to ``--end-v`` under load in that time
(`capacity_for`, from the profile's own charge table and resistance). It
prints the tracking error over the hover (RMS, max), the cell's voltage at
the start and end as the vehicle reported it (BATTERY_STATUS in the SITL's
tlog, read with pymavlink) and the thrust efficiency the runner learned.

    python tools/bench_battery_hover.py [--hover 60] [--end-v 3.6] [--speed 4]

Target: the hover holds within 2 cm throughout.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from offboard.demo.sitl_process import stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.position_source import PositionSource
from offboard.flight.runner import Runner
from offboard.flight.summary import FlightSummary
from sitl.physics.battery import open_circuit_v
from sitl.profile import load_profile

PROFILE = "cf1-2014"
START_M = (0.0, 0.0, 1.0)
TAKEOFF_S = 4.5
"""The take-off to 1 m drains the cell too, s at about hover current."""


def capacity_for(hover_s: float, end_v: float) -> float:
    """The capacity (mAh) a hover of ``hover_s`` drains from full to ``end_v``.

    At the profile's hover current plus its electronics, through its
    internal resistance: the state of charge where ``OCV - R I = end_v``,
    found on the charge table.
    """
    bat = load_profile(PROFILE).realism.battery
    current = bat.hover_current_a + bat.base_current_a
    target = end_v + bat.internal_resistance_ohm * current
    socs = np.linspace(0.0, 1.0, 10001)
    ocv = np.array([open_circuit_v(bat, s) for s in socs])
    soc_end = float(socs[np.argmin(np.abs(ocv - target))])
    used_as = current * (hover_s + TAKEOFF_S)  # A s
    return used_as / (bat.initial_soc - soc_end) / 3.6


def profile_with_capacity(folder: Path, capacity_mah: float) -> Path:
    """The shipped cf1-2014 profile with its cell's capacity replaced."""
    text = (
        Path(__file__).parents[1] / "sitl" / "profiles" / f"{PROFILE}.toml"
    ).read_text()
    text, n = re.subn(
        r"(?m)^capacity_mah = .*$", f"capacity_mah = {capacity_mah:.6g}", text
    )
    assert n == 1, "the profile's capacity_mah line"
    path = folder / f"{PROFILE}-small-cell.toml"
    path.write_text(text)
    return path


SITL_WITH_PROFILE_FILE = """
import dataclasses, sys
from sitl.cli import build_parser, config_from_args
from sitl.runner import Sitl
config = config_from_args(build_parser().parse_args(sys.argv[2:]))
Sitl(dataclasses.replace(config, profile=sys.argv[1])).run()
"""
"""The ``sitl`` command with a profile file (its ``--profile`` takes shipped names)."""


def start_sitl_with(profile: Path, *args: str) -> subprocess.Popen:
    """A SITL process flying ``profile`` (a file), with ``sitl`` flags ``args``."""
    code = [sys.executable, "-c", SITL_WITH_PROFILE_FILE, str(profile), *args]
    return subprocess.Popen(code, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def hover_mission(folder: Path, hover_s: float) -> Path:
    """A mission that holds at 1 m for ``hover_s`` (start = goal, at rest)."""
    path = folder / "hover.toml"
    pos = list(START_M)
    path.write_text(f'''name = "hover"
[vehicle]
profile = "{PROFILE}"
tilt_max_deg = 45.0
[time]
tf = {hover_s}
steps = {max(int(hover_s), 2)}
[room]
lower = [-2.5, -2.5, 0.0]
upper = [2.5, 2.5, 3.0]
[start]
position = {pos}
velocity = [0.0, 0.0, 0.0]
[final]
position = {pos}
velocity = [0.0, 0.0, 0.0]
''')
    return path


def voltages(tlog: Path) -> list[tuple[float, float]]:
    """(vehicle s, V) of every BATTERY_STATUS the SITL sent."""
    log = mavutil.mavlink_connection(str(tlog))
    out = []
    while (msg := log.recv_match(type="BATTERY_STATUS")) is not None:
        out.append((getattr(msg, "_timestamp", 0.0), msg.voltages[0] / 1000.0))
    return out


def watch_hover(runner: Runner) -> dict[str, float]:
    """What guidance holds at the last tick of the hover, filled as it flies.

    ``integral``: the z integral, m/s^2 (what it still learns: the thrust
    map's error); ``factor``: the battery's force factor (the cell's
    state); ``integral_start`` and ``factor_start`` at the hover's first tick.
    """
    guidance, seen = runner.guidance, {}
    inner = guidance.step

    def step(t, ref, est, yaw, battery_v=None):  # noqa: ANN001, ANN202
        sp = inner(t, ref, est, yaw, battery_v)
        if ref.segment == "mission":
            seen.setdefault("integral_start", float(guidance.tracker.integral[2]))
            seen.setdefault("factor_start", guidance.battery.force_factor())
            seen["integral"] = float(guidance.tracker.integral[2])
            seen["factor"] = guidance.battery.force_factor()
        return sp

    guidance.step = step
    return seen


def fly_draining_hover(
    hover_s: float, capacity_mah: float, speed: float
) -> tuple[FlightSummary, dict[str, float], list[float]]:
    """Fly the hover on a cell of ``capacity_mah`` at ``speed`` x real time.

    Returns the summary, `watch_hover`'s figures and the voltages the
    vehicle reported (BATTERY_STATUS), V.
    """
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        profile = profile_with_capacity(folder, capacity_mah)
        mission = hover_mission(folder, hover_s)
        runner = Runner(FlyConfig(mission=str(mission), connect="udpin:127.0.0.1:0",
                                  thrust_scale=1.05, position=PositionSource.MOCAP,
                                  profile=PROFILE))  # fmt: skip
        hover = watch_hover(runner)
        link = f"udpout:127.0.0.1:{runner.link.local_address[1]}"
        tlog = folder / "sitl.tlog"
        flags = ["--profile", PROFILE, "--link", link, "--speed", str(speed),
                 "--start", str(START_M[0]), str(START_M[1]), "0", "--mocap-noise",
                 "0.001", "--mocap-latency", "0.01", "--tlog", str(tlog)]  # fmt: skip
        sitl = start_sitl_with(profile, *flags)
        try:
            summary = runner.run()
        finally:
            stop_sitl(sitl)
        return summary, hover, [v for _, v in voltages(tlog)]


def main() -> None:
    """Fly the hover, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--hover", type=float, default=60.0, help="s")
    parser.add_argument("--end-v", type=float, default=3.6, help="V under load")
    parser.add_argument("--speed", type=float, default=4.0)
    args = parser.parse_args()
    capacity = capacity_for(args.hover, args.end_v)
    summary, hover, volts = fly_draining_hover(args.hover, capacity, args.speed)
    print(f"cell {capacity:.1f} mAh (the profile's 170 shrunk): a {args.hover:g} s "
          f"hover drains it to {args.end_v:g} V under load; SITL at {args.speed:g}x, "
          "realistic, mocap 1 mm / 10 ms, thrust map +5 %")  # fmt: skip
    rms, worst = 100 * summary.tracking_rms_m, 100 * summary.tracking_max_m
    takeoff = 100 * summary.segment_max_m.get("takeoff", np.nan)
    print(f"outcome {summary.outcome.value}; hover error RMS {rms:.2f} cm, "
          f"max {worst:.2f} cm; take-off max {takeoff:.2f} cm")  # fmt: skip
    if volts:
        print(f"battery: {max(volts):.3f} V at its highest, {volts[-1]:.3f} V "
              f"at the end (lowest {min(volts):.3f} V)")  # fmt: skip
    if hover:
        integral, factor = hover["integral"], hover["factor"]
        print(f"z integral {hover['integral_start']:+.2f} m/s^2 at the hover's "
              f"start, {integral:+.2f} ({100 * integral / 9.81:+.1f} % of g) at its "
              f"end; battery factor (V_ref / V)^2 {factor:.3f} at the end")  # fmt: skip
    print("target: the hover within 2 cm throughout")


if __name__ == "__main__":
    main()
