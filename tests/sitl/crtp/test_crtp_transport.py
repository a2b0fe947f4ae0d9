"""The CRTP socket over loopback UDP: one bound socket, replies to the last sender."""

import socket

import pytest
from ports import free_udp_port

from sitl.crtp.endpoint import CrtpEndpoint
from sitl.crtp.transport import offset_url, parse_crtp_url


def client(port: int) -> socket.socket:
    """A socket connected like cflib's: it accepts datagrams from that port only."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(1.0)
    s.connect(("127.0.0.1", port))
    return s


def test_urls():
    assert str(parse_crtp_url("udp://127.0.0.1:19850")) == "udp:127.0.0.1:19850"
    assert offset_url("udp:127.0.0.1:19850", 3) == "udp:127.0.0.1:19853"
    with pytest.raises(ValueError, match="'tcp:1:2': expected udp:HOST:PORT"):
        parse_crtp_url("tcp:1:2")


def test_replies_leave_the_bound_socket_for_the_last_sender(vehicle):
    port = free_udp_port()
    endpoint = CrtpEndpoint(f"udp:127.0.0.1:{port}", vehicle, lambda now: vehicle)
    a, b = client(port), client(port)
    try:
        a.send(b"\xff")  # the scan probe: answered, does not become the peer
        endpoint.poll(0.0)
        assert a.recv(64) == b"\xff"
        b.send(b"\xdd\x00")
        endpoint.poll(0.0)
        assert b.recv(64) == b"\xd1\x00\x0c\x00\x00\x00"  # connected: same port
        a.send(b"\xfc\x00ping")  # a new cflib session: a new source port
        endpoint.poll(0.0)
        assert a.recv(64) == b"\xfc\x00ping"
        assert endpoint.transport.datagrams_received == 3
        assert "1 scan probes" in endpoint.report()
    finally:
        a.close()
        b.close()
        endpoint.close()
