"""``offboard demo --mission swap4``: a swarm flight on the embedded fleet SITL.

Starts the fleet emulator (``python -m sitl --vehicles M``, a port each,
every vehicle on the ground below its mission start), flies the swarm with
`offboard.swarm_runner` over real UDP, and writes into the output folder:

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

import json
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from offboard.demo import stop_sitl
from offboard.outcome import Outcome
from offboard.swarm_file import load_swarm
from offboard.swarm_runner import SwarmConfig, SwarmFlight

DEMO_PROFILE = "cf1-2014"


def start_fleet(flight: SwarmFlight, speed: float, log: Path) -> subprocess.Popen:
    """The fleet SITL for ``flight``: a vehicle per runner, below its start."""
    links = [f"udpout:127.0.0.1:{r.link.local_address[1]}" for r in flight.runners]
    starts = [f"{c:g}" for m in flight.swarm.missions
              for c in (m.start_position[0], m.start_position[1], 0.0)]  # fmt: skip
    cmd = [sys.executable, "-m", "sitl", "--vehicles", str(len(links)),
           "--profile", DEMO_PROFILE, "--links", *links, "--speed", f"{speed:g}",
           "--start", *starts, "--seed", "1"]  # fmt: skip
    return subprocess.Popen(cmd, stderr=log.open("w"), stdout=subprocess.DEVNULL)


def _write_summary(out: Path, summary: dict) -> list[Path]:
    json_path, text_path = out / "summary.json", out / "summary.txt"
    json_path.write_text(json.dumps(summary, indent=2, default=str) + "\n")
    lines = [f"{k:26s} {v}" for k, v in summary.items() if k != "per_vehicle"]
    for name, s in summary["per_vehicle"].items():
        lines.append(f"{name}: " + ", ".join(f"{k} {v}" for k, v in s.items()))
    text_path.write_text("\n".join(lines) + "\n")
    return [text_path, json_path]


def run_swarm_demo(
    out: Path,
    swarm: str = "swap4",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
) -> tuple[Outcome, list[Path]]:
    """Fly ``swarm`` on a fresh fleet SITL; the outcome and every file written."""
    from offboard.report import render_report  # matplotlib only when needed
    from offboard.swarm_report import render_swarm_figure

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
    files += _write_summary(out, summary)
    title = (f"{flight.swarm.name}: flown separation "
             f"{summary['min_separation_flown_m']:.3f} m "
             f"(required {flight.swarm.min_separation_m:g} m)")  # fmt: skip
    files.append(render_swarm_figure(flight.paths(), flight.swarm.min_separation_m,
                                     out / "figures", title))  # fmt: skip
    for n in names:
        files += render_report(out / f"flight-{n}.rrd", out / "figures" / n)
    return swarm_outcome(summary), files


def swarm_outcome(summary: dict) -> Outcome:
    """COMPLETED, INTERRUPTED after Ctrl-C, else the first vehicle's failure."""
    if summary["outcome"] == "completed":
        return Outcome.COMPLETED
    if summary["reason"] == "interrupted":
        return Outcome.INTERRUPTED
    values = {o.value for o in Outcome}
    for s in summary["per_vehicle"].values():
        if s["outcome"] != "completed" and s["outcome"] in values:
            return Outcome(s["outcome"])
    return Outcome.TELEMETRY_LOST  # a runner process died without a summary
