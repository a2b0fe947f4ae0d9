"""Port 15, LINKCTRL: echo, source, sink, null (crtp.md §8).

- 15:0 echo: the same packet back, header and all (cflib's 10 Hz latency
  ping ``[0, f64 time]``);
- 15:1 source: ``Bitcraze Crazyflie`` padded with NULs to 30 bytes; connect
  step 1, without which cflib hangs;
- 15:2 sink and 15:3 null: nothing.
"""

from __future__ import annotations

from protocol.crtp.packet import CrtpPacket
from protocol.crtp.ports import LINK_SOURCE_LENGTH, LINK_SOURCE_MAGIC, LinkChannel

SOURCE_REPLY = LINK_SOURCE_MAGIC.ljust(LINK_SOURCE_LENGTH, b"\0")


def handle_link(pk: CrtpPacket) -> list[CrtpPacket]:
    """The reply to one LINKCTRL packet (channels 0-3 only exist)."""
    if pk.channel == LinkChannel.ECHO:
        return [pk]
    if pk.channel == LinkChannel.SOURCE:
        return [pk.reply(SOURCE_REPLY)]
    return []
