"""The MAVLink link's stand-in when the vehicle speaks CRTP only (``--link none``).

The runner's MAVLink side stays as it is (the `sitl.px4.server.VehicleServer`
still holds the vehicle's estimate and counters) but nothing goes on a
wire: `NoMavlinkLink` sends nowhere, receives nothing and has no socket.
"""

from __future__ import annotations

import math
from types import MappingProxyType

from protocol.link import LinkStats
from protocol.messages import Message

NONE_URL = "none"
"""``--link none``."""


class NoMavlinkLink:
    """A MAVLink link with no socket: sends are dropped, nothing arrives."""

    def send(self, msg: Message, via: object = None) -> bool:
        """Drop ``msg``; False (nothing was sent)."""
        return False

    def recv(self, timeout_s: float) -> list:
        """Nothing, at once (the runner waits on its CRTP socket instead)."""
        return []

    def stats(self) -> LinkStats:
        """All counts zero."""
        empty = MappingProxyType({})
        return LinkStats(0, 0, 0, 0, 0, 0, 0, empty, empty, 0, math.nan, math.nan)

    def close(self) -> None:
        """Nothing to close."""
