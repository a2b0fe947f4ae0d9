"""A refusal that is still answered: counted by reason, with its replies.

Services raise `protocol.crtp.errors.CrtpError` for what they drop; they
raise `Refused` for what the client must hear about (a parameter write
answered with the unchanged value and a console line), and the server
counts both by ``reason``.
"""

from __future__ import annotations

from collections.abc import Sequence

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket


class Refused(CrtpError):
    """Refused, and answered with ``replies``."""

    def __init__(self, reason: str, text: str, replies: Sequence[CrtpPacket]) -> None:
        super().__init__(reason, text)
        self.replies = list(replies)
