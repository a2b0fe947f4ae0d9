"""Fly a mission with the real runner against a real SITL process on loopback.

Shared by the flight tests and ``tools/fault_matrix.py``; imported as
``fly_harness`` (``tools/`` is the tools' ``sys.path[0]`` and on pytest's
``pythonpath``).
"""

from __future__ import annotations

import subprocess
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from ports import free_udp_port

from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner

SPEED = 2.5
"""Vehicle time runs this many times faster than wall time in these tests
(at 3, a 4 ms stall of a loaded 2-core machine cost a tick: the loop ran at
94 Hz and the tightest tracking bounds failed now and then)."""


@dataclass
class Flight:
    """A runner wired to a SITL, ready to ``run``."""

    runner: Runner
    sitl: subprocess.Popen
    log: list[str]

    def run_in_thread(self) -> tuple[threading.Thread, dict]:
        """Start the flight in a thread; the dict gets the summary at the end."""
        out: dict = {}
        fly = lambda: out.update(self.runner.run().to_json())  # noqa: E731
        thread = threading.Thread(target=fly)
        thread.start()
        return thread, out


@contextmanager
def sitl_and_runner(
    mission: str,
    *sitl_args: str,
    sitl_listens: bool = False,
    sitl_sends_to: Callable[[int], int] | None = None,
    sitl_stderr=subprocess.DEVNULL,
    **config,
) -> Iterator[Flight]:
    """A cf1-2014 SITL (seed 1) on the mission's start and a runner for ``mission``.

    By default the runner listens and the SITL sends to it (PX4 style); with
    ``sitl_listens`` the SITL listens on the port and the runner sends.
    ``sitl_sends_to(runner_port)`` gives the port the SITL sends to instead
    (a relay in between); ``sitl_stderr`` takes the SITL's log (a file).
    """
    log: list[str] = []
    if sitl_listens:
        port = free_udp_port()
        sitl_link = f"udpin:127.0.0.1:{port}"
        connect = f"udpout:127.0.0.1:{port}"
    else:
        connect = "udpin:127.0.0.1:0"
    runner = Runner(FlyConfig(mission=mission, connect=connect, **config),
                    progress=log.append)  # fmt: skip
    if not sitl_listens:
        port = runner.link.local_address[1]
        if sitl_sends_to is not None:
            port = sitl_sends_to(port)
        sitl_link = f"udpout:127.0.0.1:{port}"
    start = runner.mission.start_position
    sitl = start_sitl([sitl_link], [(start[0], start[1], 0.0)], stderr=sitl_stderr,
                      stdout=None, profile=DEMO_PROFILE, speed=SPEED, seed=1,
                      extra=sitl_args)  # fmt: skip
    try:
        yield Flight(runner, sitl, log)
    finally:
        runner.link.close()
        stop_sitl(sitl)
