"""The emulator's impaired link over real UDP on loopback, on a clock the test sets.

The vehicle's side is an `ImpairedLink` (latency, loss on vehicle time);
the ground station's a plain `protocol.link.UdpLink`. Nothing crosses
before the model lets it, in either direction.
"""

import math
from collections.abc import Iterator

import pytest

from protocol.codec import Codec
from protocol.link import UdpLink
from protocol.messages import Ping
from protocol.tlog import TlogWriter
from sitl.link.impaired_link import ImpairedLink
from sitl.link.impairment import ImpairmentConfig

GCS = Codec(245, 190)
VEHICLE = Codec(1, 1)


class Clock:
    """Vehicle time, moved by the test."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        """Vehicle s now."""
        return self.t


def ping(seq: int) -> Ping:
    return Ping(time_usec=seq, seq=seq, target_system=0, target_component=0)


@pytest.fixture()
def pair(tmp_path) -> Iterator[tuple[ImpairedLink, UdpLink, Clock]]:
    """A vehicle link with 100 ms latency each way, and the station it sends to."""
    clock = Clock()
    gcs = UdpLink("udpin:127.0.0.1:0", GCS)
    tlog = TlogWriter(tmp_path / "vehicle.tlog")
    vehicle = ImpairedLink(f"udpout:127.0.0.1:{gcs.local_address[1]}", VEHICLE, tlog,
                           ImpairmentConfig(latency_s=0.1), clock, seed=1)  # fmt: skip
    try:
        yield vehicle, gcs, clock
    finally:
        vehicle.close()
        tlog.close()
        gcs.close()


def test_what_the_vehicle_sends_leaves_after_the_latency(pair):
    vehicle, gcs, clock = pair
    vehicle.send(ping(1))
    assert gcs.recv(0.05) == []  # encoded and logged, not on the wire yet
    clock.t = 0.099
    vehicle.recv(0.0)
    assert gcs.recv(0.05) == []
    clock.t = 0.1
    vehicle.recv(0.0)  # the emulator's loop: this releases it
    [rx] = gcs.recv(0.5)
    assert rx.message == ping(1) and rx.src_system == 1
    assert vehicle.outgoing.stats.offered == 1 and vehicle.outgoing.pending == 0


def test_what_arrives_is_decoded_only_when_the_model_lets_it(pair):
    vehicle, gcs, clock = pair
    vehicle.send(ping(1))
    clock.t = 0.1
    vehicle.recv(0.0)
    gcs.recv(0.5)  # the station now knows the vehicle's address
    gcs.send(ping(2))
    assert vehicle.recv(0.2) == []  # on the socket at t = 0.1, due at 0.2
    assert vehicle.incoming.pending == 1
    clock.t = 0.2
    [rx] = vehicle.recv(0.0)
    assert rx.message == ping(2) and rx.src_system == 245


def test_a_lossy_link_loses_its_share_reproducibly(tmp_path):
    def sent_through(seed: int) -> list[int]:
        clock = Clock()
        with UdpLink("udpin:127.0.0.1:0", GCS) as gcs:
            vehicle = ImpairedLink(
                f"udpout:127.0.0.1:{gcs.local_address[1]}", VEHICLE, None,
                ImpairmentConfig(loss=0.3), clock, seed=seed,
            )  # fmt: skip
            try:
                got = []
                for k in range(400):
                    clock.t = k * 0.001
                    vehicle.send(ping(k % 256))
                    if k % 20 == 19:  # drained as it goes: no socket buffer limit
                        got += [r.message.seq for r in gcs.recv(0.01)]
                while batch := gcs.recv(0.1):
                    got += [r.message.seq for r in batch]
                assert vehicle.outgoing.stats.lost == 400 - len(got)
            finally:
                vehicle.close()
        return got

    first = sent_through(3)
    assert len(first) / 400 == pytest.approx(0.7, abs=5 * math.sqrt(0.21 / 400))
    assert sent_through(3) == first  # the same seed loses the same datagrams
    assert sent_through(4) != first
