"""``offboard demo``: a whole flight on the embedded SITL, every file written.

`run_demo` flies a single mission (`offboard.demo.single`) or, for a swarm
file, the swarm on the fleet SITL (`offboard.demo.swarm`), over MAVLink or
CRTP (``link``); both start the emulator through `offboard.demo.sitl_process`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from pathlib import Path

from offboard.demo.single import run_single_demo
from offboard.demo.swarm import run_swarm_demo
from offboard.flight.link import LinkKind
from offboard.flight.outcome import Outcome
from offboard.mission.swarm_file import is_swarm_file


def run_demo(
    out: Path,
    mission: str = "table_4_2",
    speed: float = 2.0,
    progress: Callable[[str], None] = print,
    stop: threading.Event | None = None,
    link: LinkKind = LinkKind.MAVLINK,
) -> tuple[Outcome, list[Path]]:
    """Fly ``mission`` (or a swarm file) on a fresh SITL; the outcome and the files."""
    if is_swarm_file(mission):
        return run_swarm_demo(out, mission, speed, progress, stop, link)
    return run_single_demo(out, mission, speed, progress, stop, link)


__all__ = ["run_demo"]
