"""Start a real SITL process on loopback and talk to it as a ground station.

The test side listens (``udpin:127.0.0.1:0``, so the kernel picks a free
port) and the SITL sends to it (``udpout``), as PX4 SITL does. Every
process is terminated (then killed) and every socket closed, also when a
test fails.
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import IO

from offboard.demo.sitl_process import start_sitl, stop_sitl
from protocol.codec import Codec, Received
from protocol.enums import MavComponent
from protocol.link import UdpLink
from protocol.messages import CommandAck, CommandLong, Message

GCS_SYSID, GCS_COMPID = 245, MavComponent.MISSION_PLANNER
DEFAULT_PROFILE = "cf21"
"""The profile ``python -m sitl`` flies without ``--profile``."""


@dataclass
class Client:
    """A ground-station side of the link with a little bookkeeping."""

    link: UdpLink
    process: subprocess.Popen
    log_file: IO[str]
    seen: list[Received] = field(default_factory=list)
    _pending: deque[Received] = field(default_factory=deque)

    def log(self) -> str:
        """What the SITL has written to stderr so far."""
        self.log_file.flush()
        self.log_file.seek(0)
        return self.log_file.read()

    def send(self, msg: Message) -> bool:
        """Send one message to the vehicle."""
        return self.link.send(msg)

    def _recv(self, timeout: float) -> None:
        got = self.link.recv(timeout)
        self.seen += got
        self._pending.extend(got)

    def pump(self, seconds: float) -> list[Received]:
        """Receive for ``seconds`` wall time; everything not yet consumed."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self._recv(min(left, 0.05))
        got = list(self._pending)
        self._pending.clear()
        return got

    def stream_for(self, seconds: float, make: Callable[[], Message]) -> None:
        """Send ``make()`` every 10 ms for ``seconds`` while receiving."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.send(make())
            self._recv(0.01)

    def wait_for(
        self,
        kind: type,
        predicate: Callable[[Received], bool] = lambda _: True,
        timeout: float = 5.0,
        during: Callable[[], None] | None = None,
    ) -> Received:
        """The first received ``kind`` message matching ``predicate``.

        ``during`` runs between receives (e.g. to keep streaming setpoints).
        """
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if during is not None:
                during()
            self._recv(0.01)
            while self._pending:
                rx = self._pending.popleft()
                if isinstance(rx.message, kind) and predicate(rx):
                    return rx
        raise AssertionError(f"no matching {kind.__name__} within {timeout} s")

    def command(
        self, command: int, *params: float, during: Callable[[], None] | None = None
    ) -> CommandAck:
        """Send a COMMAND_LONG to 1/1 and return its ACK."""
        values = dict(zip([f"param{i}" for i in range(1, 8)], params, strict=False))
        self.send(
            CommandLong(
                target_system=1,
                target_component=MavComponent.AUTOPILOT,
                command=command,
                **values,
            )  # fmt: skip
        )
        rx = self.wait_for(
            CommandAck, lambda r: r.message.command == command, during=during
        )
        return rx.message


@contextmanager
def sitl_client(*args: str, speed: float = 1.0) -> Iterator[Client]:
    """A default SITL (cf21 at the origin) sending to a fresh loopback port.

    ``args`` are further ``sitl`` flags; yields our side of the link once the
    vehicle has spoken.
    """
    link = UdpLink("udpin:127.0.0.1:0", Codec(GCS_SYSID, GCS_COMPID))
    port = link.local_address[1]
    log = tempfile.TemporaryFile(mode="w+")
    process = start_sitl([f"udpout:127.0.0.1:{port}"], [(0.0, 0.0, 0.0)],
                         profile=DEFAULT_PROFILE, speed=speed, seed=None,
                         extra=args, stderr=log, stdout=None)  # fmt: skip
    try:
        client = Client(link, process, log)
        client.wait_for(object, timeout=10.0)  # the vehicle has spoken
        yield client
    finally:
        stop_sitl(process)
        link.close()
        log.close()
