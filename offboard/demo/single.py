"""``offboard demo``: one vehicle's flight on the embedded SITL, every file written.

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

import threading
from collections.abc import Callable
from pathlib import Path

from offboard.demo.outputs import write_summary
from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.outcome import Outcome
from offboard.flight.runner import Runner
from offboard.recording.report import render_report


def run_single_demo(
    out: Path,
    mission: str = "table_4_2",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
) -> tuple[Outcome, list[Path]]:
    """Fly ``mission`` on a fresh SITL; the outcome and every file written."""
    out.mkdir(parents=True, exist_ok=True)
    config = FlyConfig(
        mission=mission, connect="udpin:127.0.0.1:0", profile=DEMO_PROFILE,
        tlog=out / "flight.tlog", record=out / "flight.rrd",
    )  # fmt: skip
    runner = Runner(config, stop, progress)
    start = runner.mission.start_position
    link = f"udpout:127.0.0.1:{runner.link.local_address[1]}"
    with (out / "sitl.log").open("w") as log:
        sitl = start_sitl([link], [(start[0], start[1], 0.0)], stderr=log, speed=speed)
    progress(f"sitl started (pid {sitl.pid}) at {speed:g}x; flying {mission}")
    try:
        summary = runner.run()
    finally:
        stop_sitl(sitl)
    files = [out / "flight.rrd", out / "flight.tlog", out / "sitl.log"]
    files += write_summary(out, summary)
    files += render_report(out / "flight.rrd", out / "figures")
    return summary.outcome, files
