"""``offboard demo --mission swap4``: a swarm flight on the embedded fleet SITL.

Starts the fleet emulator (``python -m sitl --vehicles M``, a port each,
every vehicle on the ground below its mission start), flies the swarm with
`offboard.swarm.runner` over real UDP, and writes into the output folder:

- ``swarm.rrd``: every vehicle under ``/vehicles/<name>`` (planned and
  flown paths, positions over time) and the separation over time;
- ``flight-<name>.rrd``: each vehicle's own recording (the single-flight
  layout: ``offboard report`` renders it), ``tlogs/<name>.tlog``;
- ``figures/swarm_plan_view.png`` (all paths from above, the closest
  approach, the separation over time) and ``figures/<name>/*.png`` (the
  thesis figures per vehicle);
- ``summary.txt``, ``summary.json`` and ``sitl.log``.
"""

from __future__ import annotations

import subprocess
import threading
from collections.abc import Callable
from pathlib import Path

from offboard.demo.outputs import write_summary
from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.outcome import Outcome
from offboard.mission.swarm_file import load_swarm
from offboard.recording.report import render_report
from offboard.swarm.figure import render_swarm_figure
from offboard.swarm.runner import SwarmConfig, SwarmFlight


def start_fleet(
    flight: SwarmFlight, speed: float, log: Path, profile: str = DEMO_PROFILE
) -> subprocess.Popen:
    """The fleet SITL for ``flight``: a vehicle per runner, below its start."""
    links = [f"udpout:127.0.0.1:{r.link.local_address[1]}" for r in flight.runners]
    starts = [(m.start_position[0], m.start_position[1], 0.0)
              for m in flight.swarm.missions]  # fmt: skip
    with log.open("w") as stderr:
        return start_sitl(links, starts, stderr=stderr, profile=profile, speed=speed)


def run_swarm_demo(
    out: Path,
    swarm: str = "swap4",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
) -> tuple[Outcome, list[Path]]:
    """Fly ``swarm`` on a fresh fleet SITL; the outcome and every file written."""
    (out / "tlogs").mkdir(parents=True, exist_ok=True)
    m = load_swarm(swarm).size
    config = SwarmConfig(swarm=swarm, connect=("udpin:127.0.0.1:0",) * m,
                         profile=DEMO_PROFILE, tlog_dir=out / "tlogs",
                         record_dir=out)  # fmt: skip
    flight = SwarmFlight(config, stop, progress)
    sitl = start_fleet(flight, speed, out / "sitl.log")
    progress(f"fleet sitl started (pid {sitl.pid}) at {speed:g}x: {m} vehicles")
    try:
        summary = flight.run()
    finally:
        stop_sitl(sitl)
    names = flight.swarm.vehicle_names
    files = [out / "swarm.rrd", *(out / f"flight-{n}.rrd" for n in names)]
    files += [out / "tlogs" / f"{n}.tlog" for n in names] + [out / "sitl.log"]
    files += write_summary(out, summary)
    title = (f"{flight.swarm.name}: flown separation "
             f"{summary.min_separation_flown_m:.3f} m "
             f"(required {flight.swarm.min_separation_m:g} m)")  # fmt: skip
    files.append(render_swarm_figure(flight.paths(), flight.swarm.min_separation_m,
                                     out / "figures", title))  # fmt: skip
    for n in names:
        files += render_report(out / f"flight-{n}.rrd", out / "figures" / n)
    return summary.outcome, files
