"""The CRTP port: one UDP socket, replies to the last datagram's sender.

cflib's UDP driver ``connect()``s its socket, so it accepts datagrams only
from the address it dialled: every reply leaves from this same bound
socket (crtp.md §1). cflib's source port is new on every ``open_link``,
so the peer is re-learnt from every datagram, as CrazySim does. The scan
probe (a lone ``0xFF``, from ``cflib.crtp.scan_interfaces``) is answered
with ``0xFF`` to its sender, without becoming the peer. Non-blocking; the
runner waits on `fileno` with ``select``. IPv4.
"""

from __future__ import annotations

import re
import socket
import time
from dataclasses import dataclass

from protocol.crtp.packet import SCAN_PROBE

_URL = re.compile(r"udp:(?://)?([^:/\s]+):(\d{1,5})")
URL_FORM = "udp:HOST:PORT (e.g. udp:127.0.0.1:19850)"
MAX_DRAIN = 1024
"""Datagrams read per `CrtpTransport.receive` call at most."""
_MAX_DATAGRAM = 2048  # bytes read per datagram (anything over 31 is refused later)

Address = tuple[str, int]


@dataclass(frozen=True)
class CrtpUrl:
    """Where the vehicle's CRTP socket binds."""

    host: str
    port: int

    def __str__(self) -> str:
        return f"udp:{self.host}:{self.port}"


def parse_crtp_url(url: str) -> CrtpUrl:
    """``udp:HOST:PORT`` (or ``udp://HOST:PORT``, cflib's form) as a `CrtpUrl`.

    Raises:
        ValueError: naming the URL and the expected form.
    """
    m = _URL.fullmatch(url.strip())
    if m is None or not 0 < int(m.group(2)) < 65536:
        raise ValueError(f"--crtp {url!r}: expected {URL_FORM}")
    return CrtpUrl(m.group(1), int(m.group(2)))


def offset_url(url: str, k: int) -> str:
    """``url`` with its port counted up by ``k`` (vehicle k of a fleet, CrazySim's)."""
    u = parse_crtp_url(url)
    return str(CrtpUrl(u.host, u.port + k))


class CrtpTransport:
    """The bound socket, the learnt peer and the datagram counts."""

    def __init__(self, url: str) -> None:
        """Bind ``url`` (``udp:HOST:PORT``).

        Raises:
            ValueError: a malformed URL.
            OSError: the port cannot be bound (in use, bad host).
        """
        self.url = parse_crtp_url(url)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((self.url.host, self.url.port))
        except OSError:
            self._sock.close()
            raise
        self._sock.setblocking(False)
        self.peer: Address | None = None
        self.datagrams_received = 0
        self.datagrams_sent = 0
        self.probes_answered = 0
        self._last_rx = -float("inf")

    def fileno(self) -> int:
        """The socket's descriptor (for ``select``)."""
        return self._sock.fileno()

    def receive(self) -> list[bytes]:
        """Every datagram waiting now (scan probes answered and left out)."""
        out: list[bytes] = []
        for _ in range(MAX_DRAIN):
            try:
                data, address = self._sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # an ICMP error of an earlier send: nothing to read
                continue
            self.datagrams_received += 1
            if data == SCAN_PROBE:
                self._send_to(SCAN_PROBE, address)
                self.probes_answered += 1
                continue
            self.peer = (address[0], address[1])
            self._last_rx = time.monotonic()
            out.append(data)
        return out

    def send(self, data: bytes) -> bool:
        """Send one datagram to the peer; False before any peer has spoken."""
        if self.peer is None:
            return False
        return self._send_to(data, self.peer)

    def silence_s(self) -> float:
        """Wall seconds since the peer's last datagram (inf before any)."""
        return time.monotonic() - self._last_rx

    def _send_to(self, data: bytes, address: Address) -> bool:
        try:
            self._sock.sendto(data, address)
        except OSError:  # buffer full, peer gone: a lost datagram, as on a radio
            return False
        self.datagrams_sent += 1
        return True

    def close(self) -> None:
        """Close the socket (idempotent)."""
        self._sock.close()
