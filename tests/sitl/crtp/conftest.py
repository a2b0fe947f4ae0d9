"""Fixtures of the CRTP unit tests: a vehicle, its CRTP server, a way to talk to it.

Everything is real: a `sitl.vehicle.Vehicle`, a `sitl.crtp.server.CrtpServer`
fed with datagrams, the replies decoded by `protocol.crtp`. The estimate the
server logs is the vehicle's true state (a plain value, `TrueState`), what
the emulator reports without estimate noise or latency.
"""

from collections.abc import Callable
from dataclasses import dataclass

import pytest

from protocol.crtp.packet import CrtpPacket, decode_packet
from sitl.crtp.server import CrtpServer
from sitl.profile import load_profile
from sitl.vehicle import Vehicle


@dataclass(frozen=True)
class TrueState:
    """The vehicle's true position and velocity (world, m, m/s)."""

    position_world: tuple[float, float, float]
    velocity_world: tuple[float, float, float]


def true_state(vehicle: Vehicle) -> Callable[[float], TrueState]:
    return lambda now: TrueState(vehicle.position_world, vehicle.velocity_world)


@pytest.fixture
def vehicle() -> Vehicle:
    return Vehicle(load_profile("cf21"))


@pytest.fixture
def server(vehicle: Vehicle) -> CrtpServer:
    return CrtpServer(vehicle, true_state(vehicle))


Talk = Callable[..., list[CrtpPacket]]


@pytest.fixture
def talk(server: CrtpServer) -> Talk:
    """``talk(port, channel, payload, now=0.0)``: the decoded replies."""

    def send(port: int, channel: int, payload: bytes = b"", now: float = 0.0):
        datagram = CrtpPacket(port, channel, payload, link_bits=3).to_bytes()
        return [decode_packet(r) for r in server.handle(datagram, now)]

    return send
