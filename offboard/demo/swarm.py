"""``offboard demo --mission swap4``: a swarm flight on the embedded fleet SITL.

Starts the fleet emulator (``python -m sitl --vehicles M``, a port each,
every vehicle on the ground below its mission start), flies the swarm with
`offboard.swarm.runner` over real UDP, and writes into the output folder:

- ``swarm.rrd``: every vehicle under ``/vehicles/<name>`` (planned and
  flown paths, positions over time) and the separation over time;
- ``flight-<name>.rrd``: each vehicle's own recording (the single-flight
  layout: ``offboard report`` renders it), ``tlogs/<name>.tlog`` (over
  CRTP ``tlogs/<name>.crtplog``, the CRTP packet log);
- ``figures/swarm_plan_view.png`` (all paths from above, the closest
  approach, the separation over time) and ``figures/<name>/*.png`` (the
  thesis figures per vehicle);
- ``summary.txt``, ``summary.json`` and ``sitl.log``.

With ``link = crtp`` (``offboard demo --mission swap4 --link crtp``) the
fleet is M Crazyflies that speak CRTP only (``sitl --vehicles M --link
none --crtp udp:127.0.0.1:P``, vehicle k on port P + k - 1) and each
runner dials its vehicle through cflib (``udp://127.0.0.1:P+k-1``): one
link per vehicle, as CrazySim serves a swarm.
"""

from __future__ import annotations

import subprocess
import threading
from collections.abc import Callable
from pathlib import Path

from offboard.demo.outputs import write_summary
from offboard.demo.sitl_process import (
    DEMO_PROFILE,
    NO_MAVLINK,
    crtp_url,
    free_udp_ports,
    start_sitl,
    stop_sitl,
    wait_for_crtp,
)
from offboard.flight.link import LinkKind
from offboard.flight.outcome import Outcome
from offboard.mission.swarm_file import load_swarm
from offboard.recording.report import render_report
from offboard.swarm.figure import render_swarm_figure
from offboard.swarm.runner import SwarmConfig, SwarmFlight, packet_log_name


def start_fleet(
    flight: SwarmFlight,
    speed: float,
    log: Path,
    profile: str = DEMO_PROFILE,
    crtp_port: int | None = None,
) -> subprocess.Popen:
    """The fleet SITL for ``flight``: a vehicle per runner, below its start.

    MAVLink: each vehicle sends to its runner's port. With ``crtp_port``
    the vehicles speak CRTP only, vehicle k on ``crtp_port + k - 1``
    (the runners dial them); this returns once every port answers.
    """
    starts = [(m.start_position[0], m.start_position[1], 0.0)
              for m in flight.swarm.missions]  # fmt: skip
    if crtp_port is None:
        links = [f"udpout:127.0.0.1:{r.link.local_address[1]}" for r in flight.runners]
        with log.open("w") as stderr:
            return start_sitl(links, starts, stderr=stderr, profile=profile,
                              speed=speed)  # fmt: skip
    with log.open("w") as stderr:
        sitl = start_sitl([NO_MAVLINK] * len(starts), starts, stderr=stderr,
                          profile=profile, speed=speed,
                          crtp=crtp_url(crtp_port))  # fmt: skip
    try:
        for k in range(len(starts)):
            wait_for_crtp(crtp_port + k, sitl)
    except BaseException:
        stop_sitl(sitl)
        raise
    return sitl


def run_swarm_demo(
    out: Path,
    swarm: str = "swap4",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
    link: LinkKind = LinkKind.MAVLINK,
) -> tuple[Outcome, list[Path]]:
    """Fly ``swarm`` on a fresh fleet SITL over ``link``; the outcome and every file."""
    (out / "tlogs").mkdir(parents=True, exist_ok=True)
    m = load_swarm(swarm).size
    crtp_port = free_udp_ports(m) if link is LinkKind.CRTP else None
    connect = (("udpin:127.0.0.1:0",) * m if crtp_port is None else
               tuple(f"udp://127.0.0.1:{crtp_port + k}" for k in range(m)))  # fmt: skip
    config = SwarmConfig(swarm=swarm, connect=connect, profile=DEMO_PROFILE,
                         tlog_dir=out / "tlogs", record_dir=out)  # fmt: skip
    flight = SwarmFlight(config, stop, progress)
    try:
        sitl = start_fleet(flight, speed, out / "sitl.log", crtp_port=crtp_port)
    except BaseException:
        flight.close()
        raise
    over = "" if crtp_port is None else f", CRTP only on ports {crtp_port}+"
    progress(f"fleet sitl started (pid {sitl.pid}) at {speed:g}x: {m} vehicles{over}")
    try:
        summary = flight.run()
    finally:
        stop_sitl(sitl)
    names = flight.swarm.vehicle_names
    files = [out / "swarm.rrd", *(out / f"flight-{n}.rrd" for n in names)]
    files += [out / "tlogs" / packet_log_name(n, c)
              for n, c in zip(names, connect, strict=True)]  # fmt: skip
    files.append(out / "sitl.log")
    files += write_summary(out, summary)
    title = (f"{flight.swarm.name}: flown separation "
             f"{summary.min_separation_flown_m:.3f} m "
             f"(required {flight.swarm.min_separation_m:g} m)")  # fmt: skip
    files.append(render_swarm_figure(flight.paths(), flight.swarm.min_separation_m,
                                     out / "figures", title))  # fmt: skip
    for n in names:
        files += render_report(out / f"flight-{n}.rrd", out / "figures" / n)
    return summary.outcome, files
