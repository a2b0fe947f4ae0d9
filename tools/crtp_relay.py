"""A CRTP link that can be cut: a UDP relay between cflib and the emulator's CRTP port.

A CRTP client dials the vehicle (cflib's UDP driver ``connect()``s its
socket to ``udp://HOST:PORT``), so the relay is what the client dials:
``udp://127.0.0.1:<relay.port>``; it forwards every datagram to the
emulator's CRTP port from its own socket, and the emulator's replies (it
answers the last sender) back to the client. `drop` cuts the link both
ways, as a Crazyradio out of range does: nothing more is forwarded, no
ICMP error tells the client (the relay's socket stays open), and what the
vehicle still sends (its log blocks keep streaming) is kept in `after_drop`
with the wall time it arrived, for a test to read what the vehicle did
once the setpoints stopped. `inject_to_client` and `inject_to_vehicle`
send a datagram from the relay's socket, so that it comes from the very
address the other side talks to (a hostile datagram cannot be told apart
by its sender); `vehicle_ms` follows the vehicle's log stamps, for hostile
log data with believable stamps. One thread; `close` stops it and closes
the socket. Imported as ``crtp_relay`` (``tools/`` is on pytest's pythonpath).
"""

from __future__ import annotations

import select
import socket
import threading
import time

LOG_PORT, LOG_DATA = 5, 2
"""CRTP port and channel of log data (``[block, ts u24 LE, values]``)."""


class CrtpRelay:
    """Forward client <-> vehicle on loopback until `drop`.

    Args:
        vehicle_port: the emulator's CRTP port on 127.0.0.1.
    """

    def __init__(self, vehicle_port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port: int = self.sock.getsockname()[1]
        self._vehicle = ("127.0.0.1", vehicle_port)
        self._client: tuple[str, int] | None = None
        self.forwarded = 0
        self.dropped = 0
        self.injected = 0
        self.vehicle_ms = 0
        """The newest log-data stamp from the vehicle, ms since its boot."""
        self.after_drop: list[tuple[float, bytes]] = []
        """(wall s, datagram) from the vehicle after `drop`."""
        self.dropped_at: float | None = None
        """Wall s (``time.monotonic``) of `drop`."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    @property
    def uri(self) -> str:
        """The cflib URI a client dials to reach the vehicle through the relay."""
        return f"udp://127.0.0.1:{self.port}"

    def inject_to_client(self, data: bytes) -> None:
        """Send ``data`` to the client as if the vehicle had sent it."""
        self._inject(data, self._client)

    def inject_to_vehicle(self, data: bytes) -> None:
        """Send ``data`` to the vehicle as if the client had sent it."""
        self._inject(data, self._vehicle)

    def _inject(self, data: bytes, to: tuple[str, int] | None) -> None:
        if to is None or self.dropped_at is not None:
            return
        try:
            self.sock.sendto(data, to)
            self.injected += 1
        except OSError:  # a full buffer drops it, as a real flood would
            pass

    def drop(self) -> None:
        """Cut the link both ways from now on."""
        self.dropped_at = time.monotonic()

    def _loop(self) -> None:
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.02)[0]:
                continue
            try:
                data, addr = self.sock.recvfrom(65_535)
            except OSError:  # ICMP port unreachable of an earlier datagram
                continue
            try:
                self._forward(data, addr[:2])
            except OSError:
                continue

    def _forward(self, data: bytes, addr: tuple[str, int]) -> None:
        from_vehicle = addr == self._vehicle
        if self.dropped_at is not None:
            self.dropped += 1
            if from_vehicle:
                self.after_drop.append((time.monotonic(), data))
            return
        if from_vehicle:
            if len(data) >= 5 and data[0] >> 4 == LOG_PORT and data[0] & 3 == LOG_DATA:
                self.vehicle_ms = int.from_bytes(data[2:5], "little")
            if self._client is not None:
                self.sock.sendto(data, self._client)
        else:
            self._client = addr
            self.sock.sendto(data, self._vehicle)
        self.forwarded += 1

    def close(self) -> None:
        """Stop forwarding and close the socket."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()
