"""``offboard demo``: one vehicle's flight on the embedded SITL, every file written.

Starts the emulator (``python -m sitl``) as a separate process on a free
loopback port, with the thesis' Crazyflie profile on the ground below the
mission's start, flies the mission with the real runner over real UDP, and
writes into the output folder:

- ``flight.rrd``: the recording (open it with ``offboard view``),
- ``flight.tlog``: every MAVLink frame both ways (pymavlink's mavlogdump
  reads it); with ``link = crtp`` instead ``flight.crtplog``, every CRTP
  packet both ways (`protocol.crtp.packet_log.read_packet_log` reads it),
- ``figures/*.png``: the thesis' figures (``offboard report``),
- ``summary.txt`` and ``summary.json``: the flight summary,
- ``sitl.log``: the emulator's state changes.

It needs no display and exits with the flight's exit code. With ``link =
crtp`` (``offboard demo --link crtp``) the emulator is a Crazyflie that
speaks CRTP only (``--link none --crtp``) and the runner flies it through
cflib over ``udp://`` (`offboard.flight.link.crtp_link`).
"""

from __future__ import annotations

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
from offboard.flight.config import FlyConfig
from offboard.flight.link import LinkKind
from offboard.flight.outcome import Outcome
from offboard.flight.runner import Runner
from offboard.flight.summary import FlightSummary
from offboard.recording.report import render_report

PACKET_LOGS = {LinkKind.MAVLINK: "flight.tlog", LinkKind.CRTP: "flight.crtplog"}
"""The packet log the demo writes, by link."""


def run_single_demo(
    out: Path,
    mission: str = "table_4_2",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
    link: LinkKind = LinkKind.MAVLINK,
) -> tuple[Outcome, list[Path]]:
    """Fly ``mission`` on a fresh SITL over ``link``; the outcome and every file."""
    out.mkdir(parents=True, exist_ok=True)
    fly = _crtp_flight if link is LinkKind.CRTP else _mavlink_flight
    summary = fly(out, mission, speed, progress, stop)
    files = [out / "flight.rrd", out / PACKET_LOGS[link], out / "sitl.log"]
    files += write_summary(out, summary)
    files += render_report(out / "flight.rrd", out / "figures")
    return summary.outcome, files


def _mavlink_flight(
    out: Path,
    mission: str,
    speed: float,
    progress: Callable[[str], None],
    stop: threading.Event | None,
) -> FlightSummary:
    """The runner listens, the SITL sends to it (PX4 style)."""
    config = FlyConfig(
        mission=mission, connect="udpin:127.0.0.1:0", profile=DEMO_PROFILE,
        tlog=out / PACKET_LOGS[LinkKind.MAVLINK], record=out / "flight.rrd",
    )  # fmt: skip
    runner = Runner(config, stop, progress)
    start = runner.mission.start_position
    link = f"udpout:127.0.0.1:{runner.link.local_address[1]}"
    with (out / "sitl.log").open("w") as log:
        sitl = start_sitl([link], [(start[0], start[1], 0.0)], stderr=log, speed=speed)
    progress(f"sitl started (pid {sitl.pid}) at {speed:g}x; flying {mission}")
    try:
        return runner.run()
    finally:
        stop_sitl(sitl)


def _crtp_flight(
    out: Path,
    mission: str,
    speed: float,
    progress: Callable[[str], None],
    stop: threading.Event | None,
) -> FlightSummary:
    """A CRTP-only SITL on a free port; the runner dials it through cflib."""
    port = free_udp_ports()
    config = FlyConfig(
        mission=mission, connect=f"udp://127.0.0.1:{port}", profile=DEMO_PROFILE,
        tlog=out / PACKET_LOGS[LinkKind.CRTP], record=out / "flight.rrd",
    )  # fmt: skip
    runner = Runner(config, stop, progress)
    start = runner.mission.start_position
    with (out / "sitl.log").open("w") as log:
        sitl = start_sitl([NO_MAVLINK], [(start[0], start[1], 0.0)], stderr=log,
                          speed=speed, crtp=crtp_url(port))  # fmt: skip
    try:
        wait_for_crtp(port, sitl)
        progress(f"sitl started (pid {sitl.pid}) at {speed:g}x, CRTP only on port "
                 f"{port}; flying {mission} through cflib")  # fmt: skip
        return runner.run()
    finally:
        runner.vehicle.close()
        stop_sitl(sitl)
