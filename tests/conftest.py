"""Suite-wide checks: the unit tier starts no process; no test leaks one or a port.

A test not marked ``flight`` runs (setup, call, teardown) under
`process_guard.ProcessGuard`: starting Python in a child fails it, naming
the marker (``tests/support/process_guard.py`` says what is caught).

No test leaves a child process running or a UDP port bound: at start the
pytest process makes itself a *child subreaper*
(``prctl(PR_SET_CHILD_SUBREAPER)``, Linux), so a grandchild whose parent
died (a SITL started by a killed ``offboard fly``) is re-parented to pytest
instead of to init and stays visible. At the end of the session every live
process whose parent is pytest is a leak (zombies are reaped, they are
dead), and so is every UDP socket pytest itself still holds open (found
through ``/proc/self/fd`` and ``/proc/net/udp``). Leaks are printed and
fail the run (exit status 1), after being cleaned up so they do not
outlive it.
"""

from __future__ import annotations

import ctypes
import gc
import os
import signal
import time
from pathlib import Path

import pytest
from machine_load import MachineLoad
from process_guard import MARKER, guarded_phase

PR_SET_CHILD_SUBREAPER = 36
"""prctl option number (linux/prctl.h)."""


def pytest_configure(config: pytest.Config) -> None:
    """Adopt orphaned descendants, so they are found at the end."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: direct children only
        pass


def _is_flight(item: pytest.Item) -> bool:
    return item.get_closest_marker(MARKER) is not None


@pytest.hookimpl(wrapper=True)
def pytest_runtest_setup(item: pytest.Item):
    """Fixtures of a unit test (module-scoped ones too) start no process."""
    return (yield from guarded_phase(item.nodeid, _is_flight(item)))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item):
    """A unit test starts no process; a flight test's call window is noted."""
    if _is_flight(item):
        item.stash[_CALL] = (time.monotonic(), MachineLoad.now())
    return (yield from guarded_phase(item.nodeid, _is_flight(item)))


_CALL = pytest.StashKey[tuple[float, MachineLoad]]()


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """A failed flight test's report says what the machine did meanwhile."""
    report = yield
    if report.when == "call" and report.failed and _CALL in item.stash:
        start, clock = item.stash[_CALL]
        text = clock.report(time.monotonic() - start)
        report.sections.append(("machine during the call", text))
    return report


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item: pytest.Item, nextitem: pytest.Item | None):
    """Nor does its teardown."""
    return (yield from guarded_phase(item.nodeid, _is_flight(item)))


def _children(pid: int) -> dict[int, tuple[str, str]]:
    """Processes whose parent is ``pid``: {pid: (state letter, command line)}."""
    found: dict[int, tuple[str, str]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ")
        except OSError:
            continue
        # "pid (comm) state ppid ...": comm may hold spaces; split after ')'.
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[1]) == pid:
            found[int(entry.name)] = (fields[0], cmdline.decode(errors="replace"))
    return found


def _reap_zombies(children: dict[int, tuple[str, str]]) -> None:
    for pid, (state, _) in children.items():
        if state == "Z":
            try:
                os.waitpid(pid, os.WNOHANG)
            except ChildProcessError:
                pass


def _udp_ports_by_inode() -> dict[str, str]:
    """Socket inode -> 'host:port' for every UDP (v4 and v6) socket."""
    ports: dict[str, str] = {}
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            host_hex, port_hex = fields[1].rsplit(":", 1)
            host = host_hex
            if len(host_hex) == 8:  # IPv4, little-endian hex
                host = ".".join(str(b) for b in bytes.fromhex(host_hex)[::-1])
            ports[fields[9]] = f"{host}:{int(port_hex, 16)}"
    return ports


def _own_udp_sockets() -> list[str]:
    """'fd N: port P' for every UDP socket this process holds open."""
    ports = _udp_ports_by_inode()
    held = []
    for fd in Path("/proc/self/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inode = target[len("socket:[") : -1]
            if inode in ports:
                held.append(f"fd {fd.name}: udp {ports[inode]}")
    return held


def leaks() -> tuple[list[str], list[str]]:
    """(live child processes, open UDP sockets) of this process right now."""
    gc.collect()  # sockets nobody references any more close here
    children = _children(os.getpid())
    _reap_zombies(children)
    alive = [
        f"pid {pid} ({state}): {cmd}"
        for pid, (state, cmd) in children.items()
        if state != "Z"
    ]
    return alive, _own_udp_sockets()


def _kill(pids: list[int]) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    time.sleep(0.2)
    _reap_zombies(_children(os.getpid()))


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """Fail the run loudly if a process or a UDP port outlived its test."""
    alive, sockets = leaks()
    if alive:  # give a process being stopped right now a moment
        time.sleep(1.0)
        alive, sockets = leaks()
    if not alive and not sockets:
        return
    lines = ["", "=" * 30 + " LEAKED BY THE TESTS " + "=" * 30]
    lines += [f"child process still running: {a}" for a in alive]
    lines += [f"UDP socket still open: {s}" for s in sockets]
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    text = "\n".join(lines)
    if reporter is not None:
        reporter.write_line(text, red=True, bold=True)
    else:
        print(text)
    _kill([int(a.split()[1]) for a in alive])
    session.exitstatus = pytest.ExitCode.TESTS_FAILED
