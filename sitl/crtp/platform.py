"""Port 13, PLATFORM: versions and platform commands (crtp.md §8).

- 13:1 ``[0]`` protocol version: ``[0, int32 12]`` (current firmware; cflib
  then uses TOC v2 and the supervisor); ``[1]`` firmware version: ``[1,
  tag]``; ``[2]`` device type: ``[2, name]``;
- 13:0 platform commands (continuous wave, the deprecated arm and recover,
  user notification): echoed, as the firmware does, with no effect here;
- 13:2 the app channel: not served.
"""

from __future__ import annotations

import struct

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket
from protocol.crtp.ports import PROTOCOL_VERSION, PlatformChannel, VersionCommand

FIRMWARE_TAG = b"sitl"
"""What 13:1 ``[1]`` reports as the firmware's version tag."""
DEVICE_TYPE = b"sitl"
"""What 13:1 ``[2]`` reports as the device type."""


def handle_platform(pk: CrtpPacket) -> list[CrtpPacket]:
    """The reply to one PLATFORM packet.

    Raises:
        CrtpError: ``crtp_malformed`` (an empty or unknown version query),
            ``crtp_unsupported`` (the app channel).
    """
    if pk.channel == PlatformChannel.COMMAND:
        return [pk]
    if pk.channel != PlatformChannel.VERSION:
        text = f"platform channel {pk.channel}: not served"
        raise CrtpError("crtp_unsupported", text)
    command = pk.payload[0] if pk.payload else None
    if command == VersionCommand.PROTOCOL:
        return [pk.reply(struct.pack("<Bi", command, PROTOCOL_VERSION))]
    if command == VersionCommand.FIRMWARE:
        return [pk.reply(bytes([command]) + FIRMWARE_TAG)]
    if command == VersionCommand.DEVICE_TYPE:
        return [pk.reply(bytes([command]) + DEVICE_TYPE)]
    raise CrtpError("crtp_malformed", f"version query {command}: expected 0, 1 or 2")
