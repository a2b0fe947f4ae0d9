"""A standard client, MAVSDK-Python 3.17.4 (gRPC API), flies the emulator.

The SITL runs as a subprocess in real time and sends to a free UDP port on
127.0.0.1; MAVSDK's bundled ``mavsdk_server`` listens there (``udpin://``)
and serves gRPC on another free port. MAVSDK then does what a user script
against PX4 SITL does: wait for the connection, read telemetry, arm, send
an attitude setpoint, start offboard, stop it and disarm.

``mavsdk`` 4.x on PyPI is a different, native binding without
``mavsdk.offboard``: this file needs the gRPC API pinned as ``mavsdk==3.17.4``
(``shared/notes/mavlink.md`` §0). Every await is bounded and both child
processes (the SITL and ``mavsdk_server``) are ended even when a check fails:
``System._stop_mavsdk_server`` kills the server but neither reaps it nor
stops the non-daemon thread that reads its output, which would keep pytest
from exiting if the server were left running.
"""

from __future__ import annotations

import asyncio
import math
import tempfile
import time
import warnings
from collections.abc import AsyncGenerator, Callable, Iterator
from contextlib import contextmanager
from typing import IO, TypeVar

import pytest
from ports import free_tcp_port, free_udp_port
from sitl_harness import DEFAULT_PROFILE

from offboard.demo.sitl_process import start_sitl, stop_sitl

with warnings.catch_warnings():
    # 3.17.4 warns on import that the gRPC API has moved to ``mavsdk-grpc``.
    warnings.simplefilter("ignore", FutureWarning)
    from mavsdk import System
    from mavsdk.offboard import Attitude
    from mavsdk.telemetry import FlightMode

pytestmark = pytest.mark.flight
T = TypeVar("T")

STEP_S = 5.0
"""Bound on one MAVSDK call or one telemetry sample."""
HEARTBEAT_WAIT_S = 3.0
"""A state change shows in the next 1 Hz heartbeat; MAVSDK's offboard grace."""
OFFBOARD_HOLD_S = 2.2
"""How long OFFBOARD must stay while MAVSDK streams (two heartbeats)."""
CONNECT_S = 15.0
"""Bound on ``System.connect``: it returns once mavsdk_server found a vehicle."""
FLIGHT_S = 40.0
"""Bound on the whole MAVSDK session, connection included."""


@contextmanager
def sitl_process(port: int) -> Iterator[IO[str]]:
    """A real-time SITL sending to 127.0.0.1:``port``; yields its stderr log."""
    with tempfile.TemporaryFile(mode="w+") as log:
        process = start_sitl([f"udpout:127.0.0.1:{port}"], [(0.0, 0.0, 0.0)],
                             stderr=log, stdout=None, profile=DEFAULT_PROFILE,
                             speed=1.0, seed=None)  # fmt: skip
        try:
            yield log
        finally:
            stop_sitl(process)


def stop_mavsdk_server(drone: System) -> None:
    """Kill and reap the ``mavsdk_server`` this ``System`` started, if any."""
    process = drone._server_process
    drone._stop_mavsdk_server()  # kills, then resets the System
    if process is not None:
        process.wait(timeout=5)


def read_log(log: IO[str]) -> str:
    """What the SITL has written to stderr so far."""
    log.flush()
    log.seek(0)
    return log.read()


async def first(
    stream: AsyncGenerator[T, None],
    predicate: Callable[[T], bool] = lambda _: True,
    timeout: float = STEP_S,
) -> T:
    """The first item of a MAVSDK stream that matches, within ``timeout``."""

    async def scan() -> T:
        async for item in stream:
            if predicate(item):
                return item
        raise AssertionError("the stream ended")

    try:
        return await asyncio.wait_for(scan(), timeout)
    finally:
        await stream.aclose()


async def samples_for(stream: AsyncGenerator[T, None], seconds: float) -> list[T]:
    """Every item a MAVSDK stream yields within ``seconds``."""
    got: list[T] = []

    async def collect() -> None:
        async for item in stream:
            got.append(item)

    try:
        await asyncio.wait_for(collect(), seconds)
    except TimeoutError:
        pass
    finally:
        await stream.aclose()
    return got


async def fly(drone: System, port: int, log: IO[str]) -> None:
    """The MAVSDK session: connect, check telemetry, arm, offboard, disarm."""
    try:
        await asyncio.wait_for(drone.connect(f"udpin://127.0.0.1:{port}"), CONNECT_S)
    except TimeoutError:
        raise AssertionError(
            f"mavsdk_server found no vehicle within {CONNECT_S} s; SITL log:\n"
            + read_log(log)
        ) from None
    await first(drone.core.connection_state(), lambda s: s.is_connected)

    pv = await first(drone.telemetry.position_velocity_ned())
    p, v = pv.position, pv.velocity
    assert max(abs(p.north_m), abs(p.east_m), abs(p.down_m)) < 0.05, pv
    assert max(abs(v.north_m_s), abs(v.east_m_s), abs(v.down_m_s)) < 0.05, pv
    euler = await first(drone.telemetry.attitude_euler())
    assert abs(euler.roll_deg) < 2.0 and abs(euler.pitch_deg) < 2.0, euler
    q = await first(drone.telemetry.attitude_quaternion())
    assert math.hypot(q.w, q.x, q.y, q.z) == pytest.approx(1.0, abs=1e-3), q
    assert abs(q.x) < 0.02 and abs(q.y) < 0.02, q  # a rotation about z only
    assert await first(drone.telemetry.flight_mode()) is FlightMode.HOLD

    await asyncio.wait_for(drone.action.arm(), STEP_S)
    await first(drone.telemetry.armed(), bool, HEARTBEAT_WAIT_S)
    await asyncio.wait_for(drone.offboard.set_attitude(Attitude(0, 0, 0, 0.5)), STEP_S)
    await asyncio.wait_for(drone.offboard.start(), STEP_S)
    await first(
        drone.telemetry.flight_mode(),
        lambda m: m is FlightMode.OFFBOARD,
        HEARTBEAT_WAIT_S,
    )
    modes = await samples_for(drone.telemetry.flight_mode(), OFFBOARD_HOLD_S)
    assert len(modes) >= 2 and set(modes) == {FlightMode.OFFBOARD}, modes
    assert await asyncio.wait_for(drone.offboard.is_active(), STEP_S)
    pv = await first(drone.telemetry.position_velocity_ned())
    assert abs(pv.position.down_m) < 0.05, pv  # thrust 0.5 is below hover

    await asyncio.wait_for(drone.offboard.stop(), STEP_S)
    await asyncio.wait_for(drone.action.disarm(), STEP_S)
    armed = await first(drone.telemetry.armed(), lambda a: not a, HEARTBEAT_WAIT_S)
    assert armed is False
    text = read_log(log)
    assert "mode OFFBOARD" in text and "failsafe" not in text, text


@pytest.mark.timeout(60)
@pytest.mark.filterwarnings("ignore:path is deprecated:DeprecationWarning")
def test_mavsdk_arms_flies_offboard_and_disarms():
    """MAVSDK 3.17.4 connects, reads telemetry, holds OFFBOARD 2 s and disarms."""
    udp_port = free_udp_port()
    grpc_port = free_tcp_port("")  # mavsdk_server binds 0.0.0.0
    drone = System(port=grpc_port)
    start = time.monotonic()
    with sitl_process(udp_port) as log:
        try:
            asyncio.run(asyncio.wait_for(fly(drone, udp_port, log), FLIGHT_S))
        finally:
            stop_mavsdk_server(drone)
    assert time.monotonic() - start < 50.0
