"""The emulator as a child process: its command line, start and stop, in one place.

The demos, the benchmarks in ``tools/`` and the tests all fly against a
real ``python -m sitl`` process over UDP on loopback; this builds its
command line (one vehicle on ``--link``, a fleet with ``--vehicles M
--links ...``, or a fleet on one socket with ``--one-link``; with
``crtp`` CRTP too, and with the links `NO_MAVLINK` a Crazyflie that speaks
CRTP only: ``--link none --crtp udp:HOST:PORT``, vehicle k on PORT + k - 1),
starts it and always stops it (SIGTERM, so it closes its socket and tlog;
SIGKILL after ``timeout_s``). A CRTP client dials the emulator, so
`wait_for_crtp` waits until its port answers. Nothing here imports
``sitl``: the two meet on the wire only.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import IO, Any

DEMO_PROFILE = "cf1-2014"
"""The thesis vehicle; its thrust map and the SITL profile share the name."""
NO_MAVLINK = "none"
"""The link of a vehicle that speaks CRTP only (``sitl --link none``)."""
SCAN_PROBE = b"\xff"
"""cflib's scan probe; a CRTP port of the emulator answers it with the same byte."""


def sitl_command(
    links: Sequence[str],
    starts_world: Sequence[Sequence[float]],
    profile: str = DEMO_PROFILE,
    speed: float = 1.0,
    seed: int | None = 1,
    extra: Sequence[str] = (),
    one_link: bool = False,
    crtp: str | None = None,
) -> list[str]:
    """The ``python -m sitl`` command line for one vehicle per link.

    Args:
        links: a MAVLink URL per vehicle (``udpout:127.0.0.1:PORT`` sends to
            a listening runner; ``udpin:...`` listens), or `NO_MAVLINK` for
            each (CRTP only, with ``crtp``); with ``one_link`` the one URL
            every vehicle shares.
        starts_world: where each vehicle starts, world m (x, y, z).
        profile: the SITL profile (``cf1-2014``, ``cf21``).
        speed: vehicle seconds per wall second.
        seed: the emulator's noise seed (None: its default).
        extra: further ``sitl`` flags, as given.
        one_link: a fleet of ``len(starts_world)`` vehicles on one socket
            (``--one-link``, messages routed by target system id).
        crtp: ``udp:HOST:PORT``: serve CRTP there too (vehicle k on PORT + k - 1).
    """
    crtp_only = bool(links) and all(link == NO_MAVLINK for link in links)
    if crtp_only and crtp is None and "--crtp" not in extra:
        raise ValueError(f"links {list(links)}: a vehicle without MAVLink needs crtp")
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
    elif crtp_only:
        cmd += ["--vehicles", str(len(links)), "--link", NO_MAVLINK]
    else:
        cmd += ["--vehicles", str(len(links)), "--links", *links]
    if crtp is not None:
        cmd += ["--crtp", crtp]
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


def free_udp_ports(count: int = 1, host: str = "127.0.0.1", tries: int = 50) -> int:
    """The first of ``count`` consecutive UDP ports free on ``host`` right now.

    For the emulator's CRTP ports (vehicle k on PORT + k - 1): bind them,
    read the first, close.

    Raises:
        OSError: no such block found in ``tries`` attempts.
    """
    for _ in range(tries):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as first:
            first.bind((host, 0))
            base = first.getsockname()[1]
            rest = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                    for _ in range(count - 1)]  # fmt: skip
            try:
                for k, sock in enumerate(rest, start=1):
                    sock.bind((host, base + k))
                return base
            except OSError:
                continue
            finally:
                for sock in rest:
                    sock.close()
    raise OSError(f"no {count} consecutive free UDP ports on {host}")


def crtp_url(port: int, host: str = "127.0.0.1") -> str:
    """The emulator's ``--crtp`` value for ``port``: ``udp:HOST:PORT``."""
    return f"udp:{host}:{port}"


def wait_for_crtp(
    port: int,
    process: subprocess.Popen,
    timeout_s: float = 10.0,
    host: str = "127.0.0.1",
) -> None:
    """Return once the emulator's CRTP port answers cflib's scan probe.

    Raises:
        RuntimeError: the process exited, or no answer within ``timeout_s`` wall s.
    """
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if process.poll() is not None:
            raise RuntimeError(f"sitl exited ({process.returncode}) before serving "
                               f"CRTP on {host}:{port}")  # fmt: skip
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.settimeout(0.1)
            try:
                probe.connect((host, port))
                probe.send(SCAN_PROBE)
                if probe.recv(64) == SCAN_PROBE:
                    return
            except OSError:  # refused (not bound yet) or timed out
                time.sleep(0.05)
    raise RuntimeError(f"sitl: no CRTP on {host}:{port} within {timeout_s:g} s")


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
