"""The CRTP face of one vehicle as the runner drives it: a socket and a server.

`CrtpEndpoint.poll` drains the socket and answers every datagram at once
(from the same socket, to the last sender); `push` sends the log data
due; `next_event` tells the runner when to stop stepping for it. The
runner waits on `fileno` with ``select`` next to its MAVLink socket.
"""

from __future__ import annotations

from collections import Counter

from sitl.crtp.localization import Fuse
from sitl.crtp.log_variables import EstimateSource
from sitl.crtp.server import CrtpServer
from sitl.crtp.transport import CrtpTransport
from sitl.px4.rejections import summary
from sitl.vehicle import Vehicle


class CrtpEndpoint:
    """One vehicle's CRTP port."""

    def __init__(
        self,
        url: str,
        vehicle: Vehicle,
        estimate: EstimateSource,
        owns_motors: bool = False,
        fuse: Fuse | None = None,
    ) -> None:
        """Bind ``url`` (``udp:HOST:PORT``) and serve ``vehicle`` (`CrtpServer`).

        ``fuse`` takes the external positions a client sends into the
        vehicle's estimate (`sitl.crtp.localization`).

        Raises:
            ValueError: a malformed URL.
            OSError: the port cannot be bound.
        """
        self.server = CrtpServer(vehicle, estimate, owns_motors, fuse)
        self.transport = CrtpTransport(url)

    @property
    def rejected(self) -> Counter[str]:
        """What was refused, by reason (`sitl.crtp.server.REASONS`)."""
        return self.server.rejected

    def fileno(self) -> int:
        """The socket's descriptor."""
        return self.transport.fileno()

    def poll(self, now: float) -> None:
        """Answer every datagram waiting, at vehicle time ``now`` (s)."""
        t = self.transport
        for datagram in t.receive():
            for reply in self.server.handle(datagram, now):
                t.send(reply)

    def push(self, now: float) -> None:
        """Send the log data due at vehicle time ``now`` (s)."""
        for data in self.server.due(now, self.transport.silence_s()):
            self.transport.send(data)

    def next_event(self) -> float:
        """Vehicle time of the next log sample, s (inf when none runs)."""
        return self.server.next_event()

    def report(self) -> str:
        """What came in and what was refused (the exit summary's CRTP line)."""
        t = self.transport
        return (
            f"crtp on {t.url}: received {t.datagrams_received} datagrams "
            f"({t.probes_answered} scan probes), {self.server.setpoints} setpoints; "
            f"rejected: {summary(self.server.rejected)}"
        )

    def close(self) -> None:
        """Close the socket (idempotent)."""
        self.transport.close()
