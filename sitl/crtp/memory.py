"""Port 4, MEM: the emulator has no memories (no EEPROM, decks, trajectories).

4:0 ``[1]`` (count) is answered ``[1, 0]``, connect step 6; with a count of
0 cflib asks nothing more. Details of a memory id, reads and writes refer
to memories that do not exist and are refused.
"""

from __future__ import annotations

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket
from protocol.crtp.ports import MemChannel, MemCommand

MEMORY_COUNT = 0


def handle_memory(pk: CrtpPacket) -> list[CrtpPacket]:
    """The reply to one MEM packet.

    Raises:
        CrtpError: ``crtp_unknown_id`` (any memory id), ``crtp_malformed``.
    """
    command = pk.payload[0] if pk.payload else None
    if pk.channel == MemChannel.INFO and command == MemCommand.COUNT:
        return [pk.reply(bytes([MemCommand.COUNT, MEMORY_COUNT]))]
    if pk.channel == MemChannel.INFO and command != MemCommand.DETAILS:
        raise CrtpError("crtp_malformed", f"memory info command {command}: expected 1")
    raise CrtpError(
        "crtp_unknown_id", f"memory channel {pk.channel}: there are no memories"
    )
