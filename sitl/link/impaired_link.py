"""The emulator's UDP link with `sitl.link.impairment` applied both ways.

`ImpairedLink` is a `protocol.link.UdpLink` whose datagrams pass through
two `Impairment` models on vehicle time: what the vehicle sends is encoded
(and written to the tlog) at once, then delayed, lost or duplicated on its
way to the socket; what arrives on the socket is held in the receive model
and decoded (and counted and logged) only when it "arrives". The tlog is
thus the vehicle's own view: everything it sent, and what it received.

The motion-capture samples go out over the same socket, so they suffer the
same impairments (as when the mocap stream shares the radio link).

Call `recv` often (the emulator's loop does every pass): it is also what
releases delayed outgoing datagrams.
"""

from __future__ import annotations

from collections.abc import Callable

from protocol.codec import Codec, Received
from protocol.link import Address, UdpLink
from protocol.messages import Message
from protocol.tlog import TlogWriter
from sitl.link.impairment import Impairment, ImpairmentConfig

_Datagram = tuple[bytes, Address]
"""The bytes and the far end (where it goes or where it came from)."""


class ImpairedLink(UdpLink):
    """A UdpLink that loses, delays, duplicates and reorders datagrams."""

    def __init__(
        self,
        url: str,
        codec: Codec,
        tlog: TlogWriter | None,
        config: ImpairmentConfig,
        now: Callable[[], float],
        seed: int | None = None,
    ) -> None:
        """Open the socket.

        Args:
            url: ``udpin:HOST:PORT`` or ``udpout:HOST:PORT``.
            codec: Encodes and decodes frames.
            tlog: Records sent frames when encoded, received ones when they
                arrive through the impairment.
            config: The impairments, the same both ways.
            now: The vehicle clock [s].
            seed: Seeds both directions (``None``: random).
        """
        super().__init__(url, codec, tlog)
        self.impairment = config
        self._now = now
        base = None if seed is None else 2 * seed
        self.outgoing: Impairment[_Datagram] = Impairment(config, base)
        self.incoming: Impairment[_Datagram] = Impairment(
            config, None if base is None else base + 1
        )
        self._releasing = False

    def send(self, msg: Message, via: Codec | None = None) -> bool:
        """Encode ``msg`` now; it reaches the socket when the model says."""
        sent = super().send(msg, via)
        self._release_outgoing()
        return sent

    def recv(self, timeout_s: float) -> list[Received]:
        """Read the socket into the receive model; the frames that arrived."""
        super().recv(timeout_s)
        self._release_outgoing()
        now = self._now()
        received: list[Received] = []
        for data, address in self.incoming.due(now):
            received.extend(super()._on_datagram(data, address))
        return received

    def _send_datagram(self, data: bytes, peer: Address) -> bool:
        if self._releasing:
            return super()._send_datagram(data, peer)
        self.outgoing.offer(self._now(), (data, peer))
        return True

    def _on_datagram(self, data: bytes, address: Address) -> list[Received]:
        self.incoming.offer(self._now(), (data, address))
        return []

    def _release_outgoing(self) -> None:
        self._releasing = True
        try:
            for data, peer in self.outgoing.due(self._now()):
                super()._send_datagram(data, peer)
        finally:
            self._releasing = False
