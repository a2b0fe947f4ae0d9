"""The emulator as a child process: its command line, start and stop, in one place.

The demos, the benchmarks in ``tools/`` and the tests all fly against a
real ``python -m sitl`` process over UDP on loopback; this builds its
command line (one vehicle on ``--link``, a fleet with ``--vehicles M
--links ...``, or a fleet on one socket with ``--one-link``), starts it
and always stops it (SIGTERM, so it closes its socket and tlog; SIGKILL
after ``timeout_s``). Nothing here imports ``sitl``: the two meet on the
wire only.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import IO, Any

DEMO_PROFILE = "cf1-2014"
"""The thesis vehicle; its thrust map and the SITL profile share the name."""


def sitl_command(
    links: Sequence[str],
    starts_world: Sequence[Sequence[float]],
    profile: str = DEMO_PROFILE,
    speed: float = 1.0,
    seed: int | None = 1,
    extra: Sequence[str] = (),
    one_link: bool = False,
) -> list[str]:
    """The ``python -m sitl`` command line for one vehicle per link.

    Args:
        links: a MAVLink URL per vehicle (``udpout:127.0.0.1:PORT`` sends to
            a listening runner; ``udpin:...`` listens); with ``one_link``
            the one URL every vehicle shares.
        starts_world: where each vehicle starts, world m (x, y, z).
        profile: the SITL profile (``cf1-2014``, ``cf21``).
        speed: vehicle seconds per wall second.
        seed: the emulator's noise seed (None: its default).
        extra: further ``sitl`` flags, as given.
        one_link: a fleet of ``len(starts_world)`` vehicles on one socket
            (``--one-link``, messages routed by target system id).
    """
    if one_link and len(links) != 1:
        raise ValueError(f"{len(links)} links with one_link: expected one")
    if not one_link and len(links) != len(starts_world):
        raise ValueError(f"{len(links)} links for {len(starts_world)} start positions")
    start = [f"{float(c):g}" for p in starts_world for c in p]
    cmd = [sys.executable, "-m", "sitl", "--profile", profile, "--speed", f"{speed:g}"]
    if one_link:
        cmd += ["--vehicles", str(len(starts_world)), "--one-link", "--link", links[0]]
    elif len(links) == 1:
        cmd += ["--link", links[0]]
    else:
        cmd += ["--vehicles", str(len(links)), "--links", *links]
    cmd += ["--start", *start]
    if seed is not None:
        cmd += ["--seed", str(seed)]
    return cmd + list(extra)


def start_sitl(
    links: Sequence[str],
    starts_world: Sequence[Sequence[float]],
    stderr: IO[Any] | int | None = subprocess.DEVNULL,
    stdout: IO[Any] | int | None = subprocess.DEVNULL,
    **options: Any,
) -> subprocess.Popen:
    """Start the emulator (`sitl_command` ``options``); the caller stops it."""
    cmd = sitl_command(links, starts_world, **options)
    return subprocess.Popen(cmd, stderr=stderr, stdout=stdout)


def stop_sitl(process: subprocess.Popen, timeout_s: float = 5.0) -> None:
    """SIGTERM the process (it closes its socket and tlog); SIGKILL after ``timeout_s``.

    Safe on a process that has already exited; it is always reaped.
    """
    if process.poll() is None:
        process.terminate()
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=timeout_s)


@contextmanager
def running_sitl(
    links: Sequence[str], starts_world: Sequence[Sequence[float]], **options: Any
) -> Iterator[subprocess.Popen]:
    """`start_sitl` for the ``with`` block, stopped at its end whatever happens."""
    process = start_sitl(links, starts_world, **options)
    try:
        yield process
    finally:
        stop_sitl(process)
