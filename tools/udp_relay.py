"""A UDP relay between a SITL and a runner that can inject datagrams.

The SITL sends to the relay (``udpout:127.0.0.1:<relay.port>``), the relay
forwards to the runner from the same socket and passes the runner's
replies back, so an injected datagram reaches the runner from the very
address its vehicle speaks from: it cannot be told apart by address and
goes through the whole decode and belief path. ``inject_to_sitl`` reaches
the SITL (whose udpout socket is connected to the relay) from its runner's
address the same way. The relay also follows the
vehicle's time (ATTITUDE stamps), for hostile frames with believable
stamps. One thread; ``close`` stops it and closes the socket.
"""

from __future__ import annotations

import select
import socket
import threading

from protocol.codec import Codec
from protocol.messages import Attitude


class Relay:
    """Forward SITL <-> runner on loopback; ``inject`` toward the runner."""

    def __init__(self, runner_port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port: int = self.sock.getsockname()[1]
        self._runner = ("127.0.0.1", runner_port)
        self._sitl: tuple[str, int] | None = None
        self._codec = Codec(250, 250)
        self.vehicle_t = 0.0
        self.forwarded = 0
        self.injected = 0
        self.injected_to_sitl = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def inject(self, data: bytes) -> None:
        """Send ``data`` to the runner as if the vehicle had sent it."""
        try:
            self.sock.sendto(data, self._runner)
            self.injected += 1
        except OSError:  # a full buffer drops it, as a real flood would
            pass

    def inject_to_sitl(self, data: bytes) -> None:
        """Send ``data`` to the SITL as if the runner had sent it."""
        if self._sitl is None:
            return
        try:
            self.sock.sendto(data, self._sitl)
            self.injected_to_sitl += 1
        except OSError:
            pass

    def _loop(self) -> None:
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.02)[0]:
                continue
            try:
                data, addr = self.sock.recvfrom(65_535)
            except OSError:
                continue
            try:
                self._forward(data, addr[:2])
            except OSError:  # ICMP port unreachable of an earlier datagram
                continue

    def _forward(self, data: bytes, addr: tuple[str, int]) -> None:
        if addr == self._runner:
            if self._sitl is not None:
                self.sock.sendto(data, self._sitl)
            return
        self._sitl = addr
        self.sock.sendto(data, self._runner)
        self.forwarded += 1
        for rx in self._codec.decode(data):
            if isinstance(rx.message, Attitude):
                self.vehicle_t = rx.message.time_boot_ms * 1e-3

    def close(self) -> None:
        """Stop forwarding and close the socket."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()
