"""protocol.link and protocol.tlog over real UDP sockets on 127.0.0.1.

Every link is opened through the ``links`` fixture, which closes it at
teardown; every wait is a bounded ``recv``.
"""

import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator

import pytest
from ports import free_udp_port

from protocol import messages as m
from protocol.codec import Codec, Received
from protocol.enums import TYPE_MASK_ATTITUDE, MavAutopilot, MavCmd, MavType
from protocol.errors import ProtocolError
from protocol.link import UdpLink, UdpUrl, parse_udp_url
from protocol.modes import BaseMode, MavState
from protocol.signing import SigningConfig
from protocol.tlog import FLUSH_INTERVAL_S, TlogWriter

pytestmark = pytest.mark.timeout(60)

HEARTBEAT = m.Heartbeat(
    type=MavType.QUADROTOR,
    autopilot=MavAutopilot.PX4,
    base_mode=BaseMode.CUSTOM_MODE_ENABLED,
    custom_mode=0,
    system_status=MavState.STANDBY,
)
GCS_HEARTBEAT = m.Heartbeat(
    type=MavType.GCS,
    autopilot=MavAutopilot.INVALID,
    base_mode=0,
    custom_mode=0,
    system_status=MavState.ACTIVE,
)
SETPOINT = m.SetAttitudeTarget(
    time_boot_ms=1,
    target_system=1,
    target_component=1,
    type_mask=TYPE_MASK_ATTITUDE,
    q_ned_frd=(1.0, 0.0, 0.0, 0.0),
    thrust=0.5,
)
ARM = m.CommandLong(
    target_system=1,
    target_component=1,
    command=MavCmd.COMPONENT_ARM_DISARM,
    param1=1.0,
)
ATTITUDE = m.AttitudeQuaternion(time_boot_ms=5, q_ned_frd=(1.0, 0.0, 0.0, 0.0))
ODOMETRY = m.Odometry(
    time_usec=5, pos_ned=(0.0, 0.0, -1.0), q_ned_frd=(1.0, 0.0, 0.0, 0.0)
)

OpenLink = Callable[..., UdpLink]


@pytest.fixture
def links() -> Iterator[OpenLink]:
    """Open UdpLinks with ``links(url, codec, tlog)``; all closed at teardown."""
    opened: list[UdpLink] = []

    def open_link(url: str, codec: Codec | None = None, tlog=None) -> UdpLink:
        link = UdpLink(url, codec or Codec(1, 1), tlog)
        opened.append(link)
        return link

    yield open_link
    for link in opened:
        link.close()


@pytest.fixture
def pair(links: OpenLink) -> tuple[UdpLink, UdpLink]:
    """A vehicle listening on a free port and a client sending to it."""
    vehicle = links("udpin:127.0.0.1:0", Codec(1, 1))
    port = vehicle.local_address[1]
    client = links(f"udpout:127.0.0.1:{port}", Codec(245, 190))
    return vehicle, client


@pytest.fixture
def restore_environ() -> Iterator[None]:
    """Undo mavutil's import-time os.environ edits (MAVLINK_DIALECT, MAVLINK20)."""
    saved = os.environ.copy()
    yield
    os.environ.clear()
    os.environ.update(saved)


def recv_until(
    link: UdpLink, done: Callable[[list[Received]], bool], timeout_s: float = 2.0
) -> list[Received]:
    """Receive until ``done(everything so far)`` or the timeout."""
    received: list[Received] = []
    deadline = time.monotonic() + timeout_s
    while not done(received) and time.monotonic() < deadline:
        received += link.recv(0.05)
    return received


def types_of(received: list[Received]) -> list[type]:
    return [type(r.message) for r in received]


# --- URLs ------------------------------------------------------------------


def test_urls_parse_strictly():
    """The two accepted forms parse; port 0 only for udpin."""
    assert parse_udp_url("udpin:0.0.0.0:14540") == UdpUrl("udpin", "0.0.0.0", 14540)
    assert parse_udp_url("udpout:localhost:1") == UdpUrl("udpout", "localhost", 1)
    assert str(parse_udp_url("udpin:127.0.0.1:0")) == "udpin:127.0.0.1:0"


@pytest.mark.parametrize(
    ("url", "hint"),
    [
        ("udpin://0.0.0.0:14540", "udpin://HOST:PORT as udpin:HOST:PORT"),
        ("udp:127.0.0.1:14540", "legacy 'udp:'"),
        ("tcp:127.0.0.1:5760", "expected udpin:HOST:PORT or udpout:HOST:PORT"),
        ("udpin:14540", "expected udpin:HOST:PORT"),
        ("udpin:127.0.0.1:port", "expected udpin:HOST:PORT"),
        ("udpin:127.0.0.1:70000", "port 70000 out of range, expected 0..65535"),
        ("udpout:127.0.0.1:0", "port 0 out of range, expected 1..65535"),
        (" udpin:127.0.0.1:1", "expected udpin:HOST:PORT"),
    ],
)
def test_bad_urls_name_value_and_form(url, hint):
    """Errors quote the URL and the expected form."""
    with pytest.raises(ProtocolError, match="link URL") as error:
        parse_udp_url(url)
    assert repr(url) in str(error.value) and hint in str(error.value)


def test_unresolvable_host_is_a_protocol_error():
    """A host name that does not resolve is named in the error."""
    with pytest.raises(
        ProtocolError, match="cannot resolve host 'no-such-host.invalid'"
    ):
        UdpLink("udpout:no-such-host.invalid:14540", Codec(1, 1))


# --- exchange --------------------------------------------------------------


def test_udpin_cannot_send_before_a_peer_speaks(pair):
    """A listener has nobody to reply to until a valid frame arrives."""
    vehicle, client = pair
    assert vehicle.peer is None
    assert vehicle.send(HEARTBEAT) is False
    assert vehicle.send_raw(b"x") is False
    assert client.peer == ("127.0.0.1", vehicle.local_address[1])


def test_heartbeats_both_ways(pair):
    """Client -> vehicle, then vehicle -> client, with sources and counters."""
    vehicle, client = pair
    assert client.send(GCS_HEARTBEAT)
    (got,) = recv_until(vehicle, bool)
    assert got.message == GCS_HEARTBEAT and (got.src_system, got.src_component) == (
        245,
        190,
    )
    assert vehicle.peer == client.local_address
    assert vehicle.send(HEARTBEAT)
    (got,) = recv_until(client, bool)
    assert got.message == HEARTBEAT and got.src_system == 1
    stats = client.stats()
    assert (stats.datagrams_sent, stats.frames_sent, stats.frames_received) == (1, 1, 1)
    assert stats.bytes_sent == stats.bytes_received == len(got.raw)
    assert stats.peers[(1, 1)].heartbeats == 1
    assert vehicle.stats().peers[(245, 190)].frames == 1


def test_recv_drains_everything_waiting(pair):
    """One recv returns every datagram already queued."""
    vehicle, client = pair
    for msg in (GCS_HEARTBEAT, SETPOINT, ARM):
        client.send(msg)
    time.sleep(0.05)
    assert types_of(vehicle.recv(1.0)) == [
        m.Heartbeat,
        m.SetAttitudeTarget,
        m.CommandLong,
    ]


def test_recv_waits_at_most_its_timeout(pair):
    """With nothing to read, recv returns [] after about the timeout."""
    vehicle, _ = pair
    start = time.monotonic()
    assert vehicle.recv(0.2) == []
    assert 0.15 <= time.monotonic() - start < 1.0
    assert vehicle.recv(0) == []
    with pytest.raises(ProtocolError, match="timeout_s = -1"):
        vehicle.recv(-1)


def test_sequence_gaps_give_packet_loss(pair):
    """Frames encoded but never sent show up as loss for that (sysid, compid)."""
    vehicle, client = pair
    sender = Codec(7, 1)
    frames = [sender.encode(HEARTBEAT) for _ in range(10)]
    for index, frame in enumerate(frames):
        if index not in (2, 5, 6):
            client.send_raw(frame)
    recv_until(vehicle, lambda got: len(got) == 7)
    peer = vehicle.stats().peers[(7, 1)]
    assert (peer.frames, peer.lost) == (7, 3)
    assert peer.loss_percent == pytest.approx(30.0)


def test_repeated_sequence_number_is_not_counted_as_loss(pair):
    """A duplicated frame is not 255 lost frames."""
    vehicle, client = pair
    frame = Codec(7, 1).encode(HEARTBEAT)
    client.send_raw(frame)
    client.send_raw(frame)
    recv_until(vehicle, lambda got: len(got) == 2)
    assert vehicle.stats().peers[(7, 1)].lost == 0


def test_heartbeat_age(pair):
    """Seconds since the last HEARTBEAT of that peer; None before the first."""
    vehicle, client = pair
    assert vehicle.heartbeat_age(245, 190) is None
    client.send(ARM)
    recv_until(vehicle, bool)
    assert vehicle.heartbeat_age(245, 190) is None  # frames, but no HEARTBEAT
    client.send(GCS_HEARTBEAT)
    recv_until(vehicle, bool)
    age = vehicle.heartbeat_age(245, 190)
    assert age is not None and 0.0 <= age < 0.5
    time.sleep(0.2)
    assert vehicle.heartbeat_age(245, 190) >= 0.2
    assert vehicle.heartbeat_age(1, 1) is None


def test_timesync_round_trip_time(pair):
    """A TIMESYNC reply to this link's request gives an RTT sample."""
    vehicle, client = pair
    assert client.stats().rtt_samples == 0
    request = m.Timesync(tc1=0, ts1=time.monotonic_ns())
    client.send(request)
    (got,) = recv_until(vehicle, bool)
    vehicle.send(m.Timesync(tc1=time.monotonic_ns(), ts1=got.message.ts1))
    vehicle.send(m.Timesync(tc1=5, ts1=123))  # not an answer to our request
    recv_until(client, lambda got: len(got) == 2)
    stats = client.stats()
    assert stats.rtt_samples == 1
    assert 0.0 < stats.rtt_max_ms < 1000.0
    assert stats.rtt_mean_ms == pytest.approx(stats.rtt_max_ms, rel=1e-12)  # one
    (recent,) = client.recent_rtt_s()
    assert recent == pytest.approx(1e-3 * stats.rtt_max_ms, rel=1e-12)


def test_bad_datagrams_never_raise_and_are_counted(pair, links):
    """Garbage and truncated datagrams are counted; valid frames still arrive."""
    vehicle, client = pair
    frame = client.codec.encode(GCS_HEARTBEAT)
    client.send_raw(b"\x00\x01\x02")
    client.send_raw(frame[:7])
    client.send_raw(frame)
    got = recv_until(vehicle, bool)
    assert types_of(got) == [m.Heartbeat]
    assert dict(vehicle.stats().rejected) == {"garbage": 1, "truncated": 1}
    assert vehicle.stats().datagrams_received == 3


def test_garbage_does_not_become_the_reply_peer(links):
    """Only a datagram with a valid frame sets the udpin reply address."""
    vehicle = links("udpin:127.0.0.1:0")
    noise = links(f"udpout:127.0.0.1:{vehicle.local_address[1]}")
    noise.send_raw(b"\xfd\x09garbage")
    recv_until(vehicle, lambda _: vehicle.stats().datagrams_received == 1)
    assert vehicle.stats().datagrams_received == 1
    assert vehicle.peer is None


def test_udpout_to_a_closed_port_does_not_raise(links):
    """ICMP port-unreachable errors are swallowed by recv and send."""
    client = links(f"udpout:127.0.0.1:{free_udp_port()}")
    assert client.send(HEARTBEAT)
    assert client.recv(0.1) == []
    client.send(HEARTBEAT)  # may be refused (False), must not raise
    assert client.recv(0.1) == []


def test_signed_link(links):
    """Signed both ways when both codecs share the key."""
    config = SigningConfig(key=bytes(range(32)))
    vehicle = links("udpin:127.0.0.1:0", Codec(1, 1, config))
    port = vehicle.local_address[1]
    client = links(f"udpout:127.0.0.1:{port}", Codec(245, 190, config))
    stranger = links(f"udpout:127.0.0.1:{port}", Codec(246, 190))
    stranger.send(ARM)
    client.send(ARM)
    (got,) = recv_until(vehicle, bool)
    assert got.signed and got.src_system == 245
    assert dict(vehicle.stats().rejected) == {"unsigned": 1}


# --- lifecycle -------------------------------------------------------------


def test_port_conflicts_are_detected_and_close_releases_the_port(links):
    """SO_REUSEADDR is off: a bound port is busy until close() frees it."""
    first = links("udpin:127.0.0.1:0")
    port = first.local_address[1]
    with pytest.raises(ProtocolError, match=f"cannot bind .*{port}"):
        links(f"udpin:127.0.0.1:{port}")
    first.close()
    first.close()  # idempotent
    again = links(f"udpin:127.0.0.1:{port}")
    assert again.local_address == ("127.0.0.1", port)


def test_a_closed_link_refuses_use(links):
    """send/recv after close raise ProtocolError naming the link."""
    link = links("udpout:127.0.0.1:9")
    link.close()
    with pytest.raises(ProtocolError, match="udpout:127.0.0.1:9 is closed"):
        link.send(HEARTBEAT)
    with pytest.raises(ProtocolError, match="is closed"):
        link.recv(0.0)


def test_context_manager_closes():
    """``with UdpLink(...)`` closes the socket on exit."""
    with UdpLink("udpin:127.0.0.1:0", Codec(1, 1)) as link:
        port = link.local_address[1]
        assert link.fileno() >= 0
    with UdpLink(f"udpin:127.0.0.1:{port}", Codec(1, 1)):
        pass


# --- tlog ------------------------------------------------------------------


def exchange_logged(links: OpenLink, path) -> None:
    """Client (logging) and vehicle swap a few messages each way."""
    with TlogWriter(path) as tlog:
        vehicle = links("udpin:127.0.0.1:0", Codec(1, 1))
        port = vehicle.local_address[1]
        client = links(f"udpout:127.0.0.1:{port}", Codec(245, 190), tlog)
        for msg in (GCS_HEARTBEAT, SETPOINT, ARM):
            client.send(msg)
        recv_until(vehicle, lambda got: len(got) == 3)
        for msg in (HEARTBEAT, ATTITUDE, ODOMETRY):
            vehicle.send(msg)
        recv_until(client, lambda got: len(got) == 3)
        client.close()
        assert tlog.records == 6


def test_tlog_read_back_by_mavutil(links, tmp_path, restore_environ):
    """The tlog reader of pymavlink sees both directions, in order."""
    from pymavlink import mavutil  # tests only: it edits os.environ on import

    path = tmp_path / "flight.tlog"
    exchange_logged(links, path)
    log = mavutil.mavlink_connection(str(path))
    try:
        found = []
        while (msg := log.recv_match()) is not None:
            found.append((msg.get_type(), msg.get_srcSystem()))
    finally:
        log.close()
    assert found == [
        ("HEARTBEAT", 245),
        ("SET_ATTITUDE_TARGET", 245),
        ("COMMAND_LONG", 245),
        ("HEARTBEAT", 1),
        ("ATTITUDE_QUATERNION", 1),
        ("ODOMETRY", 1),
    ]


@pytest.mark.flight
def test_tlog_listed_by_mavlogdump(links, tmp_path):
    """``python -m pymavlink.tools.mavlogdump`` lists the logged messages."""
    path = tmp_path / "flight.tlog"
    exchange_logged(links, path)
    dump = [sys.executable, "-m", "pymavlink.tools.mavlogdump"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("MAVLINK")}
    result = subprocess.run(
        [*dump, "--show-types", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=True,
    )
    assert set(result.stdout.split()) == {
        "HEARTBEAT",
        "SET_ATTITUDE_TARGET",
        "COMMAND_LONG",
        "ATTITUDE_QUATERNION",
        "ODOMETRY",
    }
    result = subprocess.run(
        [*dump, "--show-source", "--types", "HEARTBEAT", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        check=True,
    )
    lines = result.stdout.splitlines()
    assert len(lines) == 2 and all("HEARTBEAT {" in line for line in lines)
    assert lines[0].endswith("srcSystem=245 srcComponent=190")
    assert lines[1].endswith("srcSystem=1 srcComponent=1")


def test_tlog_records_and_flushing(tmp_path):
    """Records are timestamp + frame; buffered data reaches the file in time."""
    path = tmp_path / "x.tlog"
    frame = Codec(1, 1).encode(HEARTBEAT)
    with TlogWriter(path) as tlog:
        tlog.write(frame, unix_time_us=1_700_000_000_000_000)
        time.sleep(FLUSH_INTERVAL_S + 0.05)
        tlog.flush_if_due()
        data = path.read_bytes()
        assert data == (1_700_000_000_000_000).to_bytes(8, "big") + frame
        tlog.write(frame)
    assert len(path.read_bytes()) == 2 * (8 + len(frame))
    with pytest.raises(ProtocolError, match="is closed"):
        tlog.write(frame)
    with TlogWriter(path) as tlog:  # appends
        tlog.write(frame)
    assert len(path.read_bytes()) == 3 * (8 + len(frame))
