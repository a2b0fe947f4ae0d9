"""One UDP socket speaking MAVLink, with its bookkeeping; no threads.

``UdpLink("udpin:HOST:PORT", codec)`` binds and listens: replies go to the
last peer a valid frame came from, so nothing can be sent before a peer has
spoken. ``UdpLink("udpout:HOST:PORT", codec)`` sends to HOST:PORT from an
ephemeral port and receives the replies on it (the socket is connected, so
the kernel drops datagrams from anyone else). The socket is non-blocking,
waits use ``select`` and ``SO_REUSEADDR`` is off, so a port in use is an
error rather than a silently shared port. IPv4 only.

Bookkeeping (``stats()``): datagrams, frames and bytes each way, the codec's
rejections, per peer (sysid, compid) the frame count, HEARTBEAT count and
time, and packet loss from sequence gaps, and the round-trip time of the
TIMESYNC requests this link sent.
"""

import math
import re
import select
import socket
import time
from collections import deque
from dataclasses import dataclass, field
from types import MappingProxyType, TracebackType
from typing import Literal, Self

from protocol.codec import Codec, Received
from protocol.errors import ProtocolError
from protocol.messages import Heartbeat, Message, Timesync
from protocol.tlog import TlogWriter

_URL = re.compile(r"(udpin|udpout):([^:/\s]+):(\d{1,5})")
_URL_FORM = "udpin:HOST:PORT or udpout:HOST:PORT (e.g. udpin:0.0.0.0:14540)"
_MAX_DATAGRAM = 65_535  # [bytes]
_MAX_DRAIN = 1024  # datagrams read per recv() call at most
_MAX_PENDING_TIMESYNC = 64
_RECENT_RTT = 32  # round trips kept for `UdpLink.recent_rtt_s`

Address = tuple[str, int]
PeerId = tuple[int, int]


@dataclass(frozen=True)
class UdpUrl:
    """A parsed link URL.

    Attributes:
        mode: ``"udpin"`` (bind and listen) or ``"udpout"`` (send to).
        host: IPv4 address or host name.
        port: UDP port; 0 (udpin only) picks a free one.
    """

    mode: Literal["udpin", "udpout"]
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.mode}:{self.host}:{self.port}"


def parse_udp_url(url: str) -> UdpUrl:
    """Parse ``udpin:HOST:PORT`` or ``udpout:HOST:PORT`` strictly.

    Args:
        url: The URL.

    Returns:
        The parsed URL.

    Raises:
        ProtocolError: Any other form, naming the value and the expected one.
    """
    match = _URL.fullmatch(url) if isinstance(url, str) else None
    if match is None:
        hint = ""
        if isinstance(url, str) and "://" in url:
            hint = " (write MAVSDK's udpin://HOST:PORT as udpin:HOST:PORT)"
        elif isinstance(url, str) and url.startswith("udp:"):
            hint = " (legacy 'udp:' is ambiguous; say udpin or udpout)"
        raise ProtocolError(f"link URL {url!r}: expected {_URL_FORM}{hint}")
    mode, host, port_text = match.groups()
    port = int(port_text)
    lowest = 0 if mode == "udpin" else 1
    if not lowest <= port <= 65_535:
        raise ProtocolError(
            f"link URL {url!r}: port {port} out of range, expected {lowest}..65535"
        )
    return UdpUrl(mode, host, port)  # type: ignore[arg-type]


@dataclass(frozen=True)
class PeerStats:
    """What one link saw from one (sysid, compid).

    Attributes:
        frames: Frames accepted.
        heartbeats: HEARTBEATs accepted.
        last_heartbeat_s: ``time.monotonic()`` of the last HEARTBEAT [s].
        lost: Frames missing from sequence gaps (mod 256; repeats and frames
            up to 128 behind the newest, i.e. reordered ones, are no gap).
        loss_percent: ``100 lost / (lost + frames)`` [%].
    """

    frames: int
    heartbeats: int
    last_heartbeat_s: float | None
    lost: int
    loss_percent: float


@dataclass(frozen=True)
class LinkStats:
    """A snapshot of a link's counters.

    Attributes:
        datagrams_sent: Datagrams handed to the kernel.
        frames_sent: Frames sent by ``send`` (``send_raw`` sends none).
        bytes_sent: Bytes sent.
        send_failures: Sends refused (no peer yet is not a failure).
        datagrams_received: Datagrams read.
        frames_received: Frames accepted by the codec.
        bytes_received: Bytes read.
        rejected: The codec's dropped frames by reason.
        peers: Per (sysid, compid) statistics.
        rtt_samples: TIMESYNC round trips measured.
        rtt_mean_ms: Mean TIMESYNC round-trip time [ms], NaN if none.
        rtt_max_ms: Largest TIMESYNC round-trip time [ms], NaN if none.
    """

    datagrams_sent: int
    frames_sent: int
    bytes_sent: int
    send_failures: int
    datagrams_received: int
    frames_received: int
    bytes_received: int
    rejected: MappingProxyType[str, int]
    peers: MappingProxyType[PeerId, PeerStats]
    rtt_samples: int
    rtt_mean_ms: float
    rtt_max_ms: float


@dataclass
class _PeerTrack:
    """Mutable per-peer counters behind ``PeerStats``."""

    frames: int = 0
    heartbeats: int = 0
    last_heartbeat_s: float | None = None
    last_seq: int | None = None
    lost: int = 0
    address: Address | None = None

    def count(self, received: Received, now_s: float) -> None:
        step = None if self.last_seq is None else (received.seq - self.last_seq) % 256
        if step is not None and step > 128:  # late (reordered): counted as a gap
            step, self.lost = 0, max(0, self.lost - 1)  # when it was skipped
        elif step is not None and step > 0:
            self.lost += step - 1
        if step != 0:
            self.last_seq = received.seq
        self.frames += 1
        if isinstance(received.message, Heartbeat):
            self.heartbeats += 1
            self.last_heartbeat_s = now_s

    def snapshot(self) -> PeerStats:
        total = self.lost + self.frames
        loss = 100.0 * self.lost / total if total else 0.0
        return PeerStats(
            self.frames, self.heartbeats, self.last_heartbeat_s, self.lost, loss
        )


@dataclass
class _Counters:
    """Mutable link counters behind ``LinkStats``."""

    datagrams_sent: int = 0
    frames_sent: int = 0
    bytes_sent: int = 0
    send_failures: int = 0
    datagrams_received: int = 0
    frames_received: int = 0
    bytes_received: int = 0
    rtt_samples: int = 0
    rtt_sum_s: float = 0.0
    rtt_max_s: float = 0.0
    rtt_recent_s: deque[float] = field(
        default_factory=lambda: deque(maxlen=_RECENT_RTT)
    )


class UdpLink:
    """A MAVLink endpoint on one UDP socket."""

    def __init__(self, url: str, codec: Codec, tlog: TlogWriter | None = None) -> None:
        """Open the socket.

        Args:
            url: ``udpin:HOST:PORT`` or ``udpout:HOST:PORT``.
            codec: Encodes and decodes frames (owns seq and signing).
            tlog: Records every frame sent by ``send`` and every accepted
                frame received; the caller owns and closes it.

        Raises:
            ProtocolError: Bad URL, unknown host, or the port is in use.
        """
        self.url = parse_udp_url(url)
        self.codec = codec
        self._tlog = tlog
        address = _resolve(self.url)
        self._sock: socket.socket | None = _open_socket(self.url, address)
        self._peer: Address | None = address if self.url.mode == "udpout" else None
        self._counters = _Counters()
        self._peers: dict[PeerId, _PeerTrack] = {}
        self._pending_timesync: dict[int, float] = {}

    @property
    def local_address(self) -> Address:
        """The bound (host, port), e.g. to learn the port picked for port 0."""
        host, port = self._socket().getsockname()[:2]
        return host, port

    @property
    def peer(self) -> Address | None:
        """Where ``send`` goes: the udpout target, or the last udpin peer."""
        return self._peer

    def fileno(self) -> int:
        """The socket's file descriptor, for an outer ``select``."""
        return self._socket().fileno()

    def send(self, msg: Message, via: Codec | None = None) -> bool:
        """Encode and send one message to the peer.

        Args:
            msg: A message dataclass of ``protocol.messages``.
            via: encode with this codec instead of the link's own: another
                component of the same system sharing the socket (e.g. a
                motion-capture component beside the autopilot).

        Returns:
            True if sent; False if no peer has spoken yet (udpin) or the
            kernel refused the datagram (counted in ``send_failures``).

        Raises:
            ProtocolError: The message cannot be encoded, or the link is closed.
        """
        self._socket()
        if self._peer is None:
            return False
        frame = (via or self.codec).encode(msg)
        if not self._send_datagram(frame, self._peer):
            return False
        self._counters.frames_sent += 1
        if self._tlog is not None:
            self._tlog.write(frame)
        if isinstance(msg, Timesync) and msg.tc1 == 0:
            self._remember_timesync(msg.ts1)
        return True

    def send_raw(self, data: bytes) -> bool:
        """Send arbitrary bytes as one datagram (tests, fuzzing); not logged.

        Args:
            data: The datagram.

        Returns:
            True if sent; False without a peer or if the kernel refused it.

        Raises:
            ProtocolError: The link is closed.
        """
        self._socket()
        peer = self._peer
        return peer is not None and self._send_datagram(bytes(data), peer)

    def recv(self, timeout_s: float) -> list[Received]:
        """Wait up to ``timeout_s`` for a datagram, then drain without blocking.

        Args:
            timeout_s: Longest wait for the first datagram [s], ≥ 0.

        Returns:
            Every accepted frame, in arrival order (possibly empty). Bad
            input never raises; it is counted in ``stats().rejected``.

        Raises:
            ProtocolError: Negative or NaN timeout, or the link is closed.
        """
        sock = self._socket()
        if not timeout_s >= 0:
            raise ProtocolError(f"recv timeout_s = {timeout_s}: expected ≥ 0")
        deadline = time.monotonic() + timeout_s
        received: list[Received] = []
        got_datagram = False
        while not got_datagram:
            remaining = max(0.0, deadline - time.monotonic())
            if not select.select([sock], [], [], remaining)[0]:
                break
            got_datagram = self._drain(sock, received)
            if time.monotonic() >= deadline:
                break
        if self._tlog is not None:
            self._tlog.flush_if_due()
        return received

    def peer_address(self, sysid: int, compid: int) -> Address | None:
        """Where the last frame from (sysid, compid) came from, None if never."""
        track = self._peers.get((sysid, compid))
        return None if track is None else track.address

    def pin_peer(self, address: Address) -> None:
        """Talk to ``address`` only from now on (udpin; udpout is pinned already).

        The socket is connected to it, so the kernel drops datagrams from
        anyone else (as for udpout): a stranger can no longer redirect the
        replies or cost a decode.

        Raises:
            ProtocolError: The link is closed or the address is unusable.
        """
        sock = self._socket()
        try:
            sock.connect(address)
        except OSError as exc:
            raise ProtocolError(
                f"link {self.url}: cannot pin {address} ({exc})"
            ) from exc
        self._peer = address

    def heartbeat_age(self, sysid: int, compid: int) -> float | None:
        """Seconds since the last HEARTBEAT from (sysid, compid), None if never."""
        track = self._peers.get((sysid, compid))
        if track is None or track.last_heartbeat_s is None:
            return None
        return time.monotonic() - track.last_heartbeat_s

    def stats(self) -> LinkStats:
        """A frozen snapshot of the counters."""
        c = self._counters
        mean = 1e3 * c.rtt_sum_s / c.rtt_samples if c.rtt_samples else math.nan
        peak = 1e3 * c.rtt_max_s if c.rtt_samples else math.nan
        peers = {pid: track.snapshot() for pid, track in self._peers.items()}
        return LinkStats(
            datagrams_sent=c.datagrams_sent,
            frames_sent=c.frames_sent,
            bytes_sent=c.bytes_sent,
            send_failures=c.send_failures,
            datagrams_received=c.datagrams_received,
            frames_received=c.frames_received,
            bytes_received=c.bytes_received,
            rejected=MappingProxyType(dict(self.codec.rejected)),
            peers=MappingProxyType(peers),
            rtt_samples=c.rtt_samples,
            rtt_mean_ms=mean,
            rtt_max_ms=peak,
        )

    def close(self) -> None:
        """Close the socket (releasing the port) and flush the tlog; idempotent."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None
            if self._tlog is not None:
                self._tlog.flush()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def _socket(self) -> socket.socket:
        if self._sock is None:
            raise ProtocolError(f"link {self.url} is closed")
        return self._sock

    def _send_datagram(self, data: bytes, peer: Address) -> bool:
        sock = self._socket()
        try:
            if self.url.mode == "udpout":
                sock.send(data)  # connected to peer
            else:
                sock.sendto(data, peer)
        except OSError:  # EAGAIN, ECONNREFUSED (ICMP), EMSGSIZE, ENETUNREACH
            self._counters.send_failures += 1
            return False
        self._counters.datagrams_sent += 1
        self._counters.bytes_sent += len(data)
        return True

    def _drain(self, sock: socket.socket, received: list[Received]) -> bool:
        """Read every waiting datagram; True if at least one was read."""
        got_datagram = False
        for _ in range(_MAX_DRAIN):
            try:
                data, address = sock.recvfrom(_MAX_DATAGRAM)
            except BlockingIOError:
                break
            except OSError:  # ECONNREFUSED: ICMP port unreachable (udpout)
                continue
            got_datagram = True
            received.extend(self._on_datagram(data, address[:2]))
        return got_datagram

    def _on_datagram(self, data: bytes, address: Address) -> list[Received]:
        self._counters.datagrams_received += 1
        self._counters.bytes_received += len(data)
        frames = self.codec.decode(data)
        if frames and self.url.mode == "udpin":
            self._peer = address
        now_s = time.monotonic()
        for frame in frames:
            self._counters.frames_received += 1
            peer_id = (frame.src_system, frame.src_component)
            track = self._peers.setdefault(peer_id, _PeerTrack())
            track.count(frame, now_s)
            track.address = address
            if isinstance(frame.message, Timesync) and frame.message.tc1 != 0:
                self._measure_timesync(frame.message.ts1, now_s)
            if self._tlog is not None:
                self._tlog.write(frame.raw)
        return frames

    def _remember_timesync(self, ts1: int) -> None:
        self._pending_timesync[ts1] = time.monotonic()
        while len(self._pending_timesync) > _MAX_PENDING_TIMESYNC:
            del self._pending_timesync[next(iter(self._pending_timesync))]

    def _measure_timesync(self, ts1: int, now_s: float) -> None:
        sent_s = self._pending_timesync.pop(ts1, None)
        if sent_s is None:
            return
        rtt_s = now_s - sent_s
        self._counters.rtt_samples += 1
        self._counters.rtt_sum_s += rtt_s
        self._counters.rtt_max_s = max(self._counters.rtt_max_s, rtt_s)
        self._counters.rtt_recent_s.append(rtt_s)

    def recent_rtt_s(self) -> tuple[float, ...]:
        """The latest TIMESYNC round trips (at most 32), oldest first, wall s."""
        return tuple(self._counters.rtt_recent_s)


def _resolve(url: UdpUrl) -> Address:
    """Resolve the URL's host to an IPv4 address."""
    try:
        infos = socket.getaddrinfo(
            url.host, url.port, socket.AF_INET, socket.SOCK_DGRAM
        )
    except socket.gaierror as exc:
        raise ProtocolError(
            f"link URL {url}: cannot resolve host {url.host!r} to IPv4 ({exc})"
        ) from exc
    host, port = infos[0][4][:2]
    return host, port


def _open_socket(url: UdpUrl, address: Address) -> socket.socket:
    """A non-blocking UDP socket bound (udpin) or connected (udpout)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 0)
        sock.setblocking(False)
        if url.mode == "udpin":
            sock.bind(address)
        else:
            sock.connect(address)
    except OSError as exc:
        sock.close()
        what = "bind" if url.mode == "udpin" else "connect"
        raise ProtocolError(f"link {url}: cannot {what} {address} ({exc})") from exc
    return sock
