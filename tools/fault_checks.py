"""Reading what a faulted flight left behind: SITL log lines, tlogs, runner log.

Shared by the fault tests and ``tools/fault_matrix.py`` (imported as
``fault_checks``: ``tools/`` is the tools' ``sys.path[0]`` and on pytest's
``pythonpath``). Times are vehicle seconds since the SITL started unless
said otherwise.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from pymavlink import mavutil

_SITL_LINE = re.compile(r"sitl t=\s*([0-9.]+) (.*)")
_PROGRESS = re.compile(r"t=\s*([0-9.]+) s (\w+)\s")


def sitl_events(stderr_text: str) -> list[tuple[float, str]]:
    """The SITL's state-change lines as (vehicle t, text)."""
    out = []
    for line in stderr_text.splitlines():
        m = _SITL_LINE.match(line)
        if m:
            out.append((float(m.group(1)), m.group(2)))
    return out


def failsafe_time(events: list[tuple[float, str]]) -> float | None:
    """When the SITL began its failsafe landing (AUTO.LAND), if it did.

    Either its own offboard-loss failsafe or the runner's parting NAV_LAND.
    """
    landing = ("failsafe:", "mode AUTO.LAND")
    return next((t for t, text in events if text.startswith(landing)), None)


def setpoint_stamps(tlog: Path) -> np.ndarray:
    """``time_boot_ms`` (as s) of every SET_ATTITUDE_TARGET in a tlog.

    Read by pymavlink, so the file must be readable by a ground station.
    """
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    stamps = []
    while (msg := log.recv_match(type="SET_ATTITUDE_TARGET")) is not None:
        stamps.append(msg.time_boot_ms * 1e-3)
    log.close()
    return np.array(stamps)


def tlog_record_times(tlog: Path) -> np.ndarray:
    """The UNIX time (s) of every record of a tlog, read by pymavlink."""
    log = mavutil.mavlink_connection(str(tlog), dialect="common")
    times = []
    while (msg := log.recv_match()) is not None:
        if msg.get_type() != "BAD_DATA":
            times.append(msg._timestamp)  # noqa: SLF001 - mavutil's, no accessor
    log.close()
    return np.array(times)


def last_segment(progress: list[str]) -> str | None:
    """The flight segment of the runner's last progress line, if it flew."""
    found = None
    for line in progress:
        m = _PROGRESS.match(line)
        if m:
            found = m.group(2)
    return found


def silence_s(reason: str) -> float:
    """The silence a TELEMETRY_LOST reason names ('no telemetry for 0.512 s')."""
    return float(reason.split("for ")[1].split(" s")[0])
