"""Fly over CRTP: a Crazyflie emulator that speaks CRTP only, and what its packets say.

Shared by the CRTP flight tests and ``tools/bench_tracking.py``; imported
as ``crtp_harness`` (``tools/`` is the tools' ``sys.path[0]`` and on
pytest's pythonpath).

- `crtp_sitl`: ``python -m sitl --link none --crtp udp:127.0.0.1:PORT``
  (no MAVLink at all, as a Crazyflie), started, waited for (its port
  answers cflib's scan probe) and always stopped;
- `crtp_flight`: that SITL and a `Runner` dialling it through cflib
  (``udp://127.0.0.1:PORT``), or through a `crtp_relay.CrtpRelay` that a
  test can cut;
- `mission_for`: a shipped mission flown on another vehicle file, its
  ``[vehicle]`` inheriting it (``profile = NAME``), written to a folder;
- `setpoint_rate_hz`, `extpos_sent`, `log_samples`: the setpoint stream,
  the external positions sent (``--mocap``) and the log blocks of a CRTP
  packet log (`protocol.crtp.packet_log`) or of raw datagrams, on the
  vehicle's clock (the log blocks' ms stamps).
"""

from __future__ import annotations

import re
import struct
import subprocess
import threading
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from crtp_relay import CrtpRelay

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
from offboard.flight.runner import Runner
from offboard.mission.file import resolve_mission
from protocol.crtp.packet_log import SENT, LoggedPacket
from protocol.crtp.payloads import decode_log_header, decode_rpyt
from protocol.crtp.ports import (
    CommanderChannel,
    LocalizationChannel,
    LogChannel,
    Port,
)

SPEED = 3.0
"""Vehicle seconds per wall second in these flights (as ``fly_harness.SPEED``)."""
_VEHICLE_KEYS = re.compile(r"^(mass|thrust_min|thrust_max)\s*=.*$", re.MULTILINE)


@contextmanager
def crtp_sitl(
    start_world: tuple[float, float, float],
    profile: str = DEMO_PROFILE,
    speed: float = SPEED,
    port: int | None = None,
    extra: tuple[str, ...] = (),
    stderr=subprocess.DEVNULL,
) -> Iterator[tuple[subprocess.Popen, int]]:
    """A CRTP-only SITL on ``port`` (a free one by default); the process and port."""
    port = port or free_udp_ports()
    sitl = start_sitl([NO_MAVLINK], [start_world], stderr=stderr, profile=profile,
                      speed=speed, seed=1, crtp=crtp_url(port),
                      extra=extra)  # fmt: skip
    try:
        wait_for_crtp(port, sitl)
        yield sitl, port
    finally:
        stop_sitl(sitl)


def mission_for(mission: str, profile: str, folder: Path) -> str:
    """``mission`` for the vehicle file ``profile``: its ``[vehicle]`` inherits it.

    The shipped cf1-2014 missions are returned as they are; for another
    vehicle the mission's mass and thrust limits become ``profile = NAME``
    (tilt and jerk stay), written to ``folder``.
    """
    if profile == DEMO_PROFILE:
        return mission
    text = resolve_mission(mission).read_text()
    head, sep, rest = text.partition("[vehicle]")
    body, nxt, tail = rest.partition("\n[")
    body = _VEHICLE_KEYS.sub("", body).rstrip() + f'\nprofile = "{profile}"\n'
    path = folder / f"{Path(mission).stem}-{profile}.toml"
    path.write_text(head + sep + body + nxt + tail)
    return str(path)


@dataclass
class CrtpFlight:
    """A runner dialling a CRTP-only SITL (through ``relay`` when one is asked)."""

    runner: Runner
    sitl: subprocess.Popen
    port: int
    relay: CrtpRelay | None
    log: list[str] = field(default_factory=list)

    def run_in_thread(self) -> tuple[threading.Thread, dict]:
        """Start the flight in a thread; the dict gets the summary at the end."""
        out: dict = {}
        thread = threading.Thread(
            target=lambda: out.update(self.runner.run().to_json())
        )
        thread.start()
        return thread, out


@contextmanager
def crtp_flight(
    mission: str,
    profile: str = DEMO_PROFILE,
    relay: bool = False,
    speed: float = SPEED,
    sitl_args: tuple[str, ...] = (),
    sitl_stderr=subprocess.DEVNULL,
    **config,
) -> Iterator[CrtpFlight]:
    """A ``profile`` SITL below the mission's start and a runner on it over CRTP."""
    log: list[str] = []
    port = free_udp_ports()
    the_relay = CrtpRelay(port) if relay else None
    uri = the_relay.uri if the_relay else f"udp://127.0.0.1:{port}"
    runner = Runner(FlyConfig(mission=mission, connect=uri, profile=profile, **config),
                    progress=log.append)  # fmt: skip
    start = runner.mission.start_position
    try:
        with crtp_sitl((start[0], start[1], 0.0), profile, speed, port, sitl_args,
                       sitl_stderr) as (sitl, _):  # fmt: skip
            yield CrtpFlight(runner, sitl, port, the_relay, log)
    finally:
        if runner.mocap is not None:
            runner.mocap.close()
        runner.vehicle.close()
        if the_relay is not None:
            the_relay.close()


@dataclass(frozen=True)
class LogSample:
    """One log block sample: vehicle s since boot and its floats."""

    t: float
    values: tuple[float, ...]


def log_samples(datagrams: Iterable[bytes], block_id: int) -> list[LogSample]:
    """The samples of log block ``block_id`` (all floats) among ``datagrams``."""
    out = []
    for data in datagrams:
        if data[0] >> 4 != Port.LOGGING or data[0] & 3 != LogChannel.DATA:
            continue
        block, t_ms, values = decode_log_header(data[1:])
        if block == block_id:
            floats = struct.unpack(f"<{len(values) // 4}f", values)
            out.append(LogSample(t_ms * 1e-3, floats))
    return out


def _is_setpoint(p: LoggedPacket) -> bool:
    return (p.direction == SENT and p.port == Port.COMMANDER
            and p.channel == CommanderChannel.RPYT)  # fmt: skip


def _is_extpos(p: LoggedPacket) -> bool:
    return (p.direction == SENT and p.port == Port.LOCALIZATION
            and p.channel == LocalizationChannel.EXT_POSITION)  # fmt: skip


def _on_vehicle_clock(packets: list[LoggedPacket], keep) -> list[tuple[float, bytes]]:
    """(vehicle s, payload) of the packets ``keep`` takes.

    Each is put on the vehicle's clock by the log sample received last
    before it.
    """
    vehicle_t: float | None = None
    out = []
    for p in packets:
        if (
            p.direction != SENT
            and p.port == Port.LOGGING
            and p.channel == LogChannel.DATA
        ):
            vehicle_t = decode_log_header(p.payload)[1] * 1e-3
        elif keep(p) and vehicle_t is not None:
            out.append((vehicle_t, p.payload))
    return out


def _rate(stamps: list[float]) -> float:
    span = float(np.ptp(stamps)) if len(stamps) > 1 else 0.0
    return (len(stamps) - 1) / span if span > 0 else 0.0


def extpos_sent(packets: list[LoggedPacket]) -> tuple[np.ndarray, float, int]:
    """External positions sent (6:0): (x, y, z) world m, rate, malformed.

    The rate is per vehicle second; malformed counts the payloads other
    than 12 bytes (3 float32).
    """
    sent = _on_vehicle_clock(packets, _is_extpos)
    bad = sum(len(payload) != 12 for _, payload in sent)
    xyz = [struct.unpack("<fff", pl) for _, pl in sent if len(pl) == 12]
    return np.array(xyz).reshape(-1, 3), _rate([t for t, _ in sent]), bad


def setpoint_rate_hz(packets: list[LoggedPacket]) -> tuple[int, float, float]:
    """Setpoints sent, their rate per vehicle second, the first one's thrust.

    Each setpoint is put on the vehicle's clock by the log sample received
    last before it; the rate is the count between the first and the last
    over that span.
    """
    vehicle_t: float | None = None
    stamps = []
    first_thrust = -1.0
    for p in packets:
        if (
            p.direction != SENT
            and p.port == Port.LOGGING
            and p.channel == LogChannel.DATA
        ):
            vehicle_t = decode_log_header(p.payload)[1] * 1e-3
        elif _is_setpoint(p):
            if first_thrust < 0:
                first_thrust = float(decode_rpyt(p.payload).thrust)
            if vehicle_t is not None:
                stamps.append(vehicle_t)
    span = float(np.ptp(stamps)) if len(stamps) > 1 else 0.0
    rate = (len(stamps) - 1) / span if span > 0 else 0.0
    return sum(map(_is_setpoint, packets)), rate, first_thrust
