"""``offboard demo``: a whole flight on the embedded SITL, every file written.

Starts the emulator (``python -m sitl``) as a separate process on a free
loopback port, with the thesis' Crazyflie profile on the ground below the
mission's start, flies the mission with the real runner over real UDP, and
writes into the output folder:

- ``flight.rrd``: the recording (open it with ``offboard view``),
- ``flight.tlog``: every MAVLink frame both ways (pymavlink's mavlogdump
  reads it),
- ``figures/*.png``: the thesis' figures (``offboard report``),
- ``summary.txt`` and ``summary.json``: the flight summary,
- ``sitl.log``: the emulator's state changes.

It needs no display and exits with the flight's exit code.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from offboard.outcome import Outcome
from offboard.runner import FlyConfig, Runner

DEMO_PROFILE = "cf1-2014"
"""The thesis vehicle; its thrust map and the SITL profile share the name."""


def _start_sitl(port: int, start_xy, speed: float, log: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "sitl", "--profile", DEMO_PROFILE,
           "--link", f"udpout:127.0.0.1:{port}", "--speed", f"{speed:g}",
           "--start", f"{start_xy[0]:g}", f"{start_xy[1]:g}", "0",
           "--seed", "1"]  # fmt: skip
    return subprocess.Popen(cmd, stderr=log.open("w"), stdout=subprocess.DEVNULL)


def stop_sitl(process: subprocess.Popen) -> None:
    """SIGTERM the emulator (it closes its socket and tlog); kill it after 5 s."""
    process.terminate()
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=5)


def _write_summary(out: Path, summary: dict[str, object]) -> list[Path]:
    json_path, text_path = out / "summary.json", out / "summary.txt"
    json_path.write_text(json.dumps(summary, indent=2, default=str) + "\n")
    lines = [f"{key:16s} {value}" for key, value in summary.items()]
    text_path.write_text("\n".join(lines) + "\n")
    return [text_path, json_path]


def run_demo(
    out: Path,
    mission: str = "table_4_2",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
) -> tuple[Outcome, list[Path]]:
    """Fly ``mission`` on a fresh SITL; the outcome and every file written.

    A swarm file (``[[vehicles]]``, e.g. ``swap4``) flies on the fleet SITL
    instead (`offboard.swarm_demo`).
    """
    from offboard.swarm_file import is_swarm_file

    if is_swarm_file(mission):
        from offboard.swarm_demo import run_swarm_demo

        return run_swarm_demo(out, mission, speed, progress, stop)
    out.mkdir(parents=True, exist_ok=True)
    config = FlyConfig(
        mission=mission, connect="udpin:127.0.0.1:0", profile=DEMO_PROFILE,
        tlog=out / "flight.tlog", record=out / "flight.rrd",
    )  # fmt: skip
    runner = Runner(config, stop, progress)
    start = runner.mission.start_position
    sitl = _start_sitl(runner.link.local_address[1], start, speed, out / "sitl.log")
    progress(f"sitl started (pid {sitl.pid}) at {speed:g}x; flying {mission}")
    try:
        summary = runner.run()
    finally:
        stop_sitl(sitl)
    files = [out / "flight.rrd", out / "flight.tlog", out / "sitl.log"]
    files += _write_summary(out, summary)
    from offboard.report import render_report  # matplotlib only when needed

    files += render_report(out / "flight.rrd", out / "figures")
    return Outcome(summary["outcome"]), files
