"""Console text to the client (port 0, channel 0), in packets of 30 bytes.

cflib hands each packet's UTF-8 text to ``cf.console.receivedChar``; the
emulator says there why it refused something (a parameter write it
cannot honour), so a script's user sees it where firmware messages appear.
"""

from __future__ import annotations

from protocol.crtp.packet import MAX_PAYLOAD, CrtpPacket
from protocol.crtp.ports import Port

CONSOLE_CHANNEL = 0


def console_packets(text: str) -> list[CrtpPacket]:
    """``text`` plus a newline, split into console packets (ASCII-safe)."""
    data = (text + "\n").encode("ascii", "replace")
    return [
        CrtpPacket(Port.CONSOLE, CONSOLE_CHANNEL, data[i : i + MAX_PAYLOAD])
        for i in range(0, len(data), MAX_PAYLOAD)
    ]
