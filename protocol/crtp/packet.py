"""One CRTP packet: a header byte and 0 to 30 payload bytes.

Header bits (crtp.md §1): 7-4 the port, 3-2 the "link bits", 1-0 the
channel. cflib sends the link bits as 1 (``| 0x0C``) and ignores them on
receive; the firmware replies with 0. Over UDP one datagram carries one
packet, with no checksum, sequence number or length field. The null packet
is port 15, channel 3 (``header & 0xF3 == 0xF3``); a lone ``0xFF`` byte is
cflib's scan probe.
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.crtp.errors import CrtpError

MAX_PAYLOAD = 30
"""Payload bytes at most (firmware ``CRTP_MAX_DATA_SIZE``; cflib the same)."""
NULL_MASK = 0xF3
"""``header & NULL_MASK == NULL_MASK``: a null packet (port 15, channel 3)."""
SCAN_PROBE = b"\xff"
"""cflib's ``scan_interfaces`` probe; a UDP vehicle answers it with the same byte."""


@dataclass(frozen=True)
class CrtpPacket:
    """A CRTP packet.

    Attributes:
        port: 0 ... 15.
        channel: 0 ... 3.
        payload: 0 ... 30 bytes.
        link_bits: header bits 3-2, 0 ... 3 (0 from the vehicle, 3 from cflib).
    """

    port: int
    channel: int
    payload: bytes = b""
    link_bits: int = 0

    def __post_init__(self) -> None:
        for name, value, high in (
            ("port", self.port, 15),
            ("channel", self.channel, 3),
            ("link_bits", self.link_bits, 3),
        ):
            if not isinstance(value, int) or not 0 <= value <= high:
                raise CrtpError(
                    "crtp_malformed", f"{name} = {value!r}: expected 0 ... {high}"
                )
        if len(self.payload) > MAX_PAYLOAD:
            raise CrtpError(
                "crtp_oversize",
                f"payload of {len(self.payload)} bytes: expected at most {MAX_PAYLOAD}",
            )

    @property
    def header(self) -> int:
        """The header byte."""
        return (self.port << 4) | (self.link_bits << 2) | self.channel

    @property
    def is_null(self) -> bool:
        """Port 15, channel 3: a null packet (dropped by the firmware)."""
        return self.header & NULL_MASK == NULL_MASK

    def to_bytes(self) -> bytes:
        """The datagram: header byte + payload."""
        return bytes([self.header]) + bytes(self.payload)

    def reply(self, payload: bytes) -> CrtpPacket:
        """A packet on the same port and channel, link bits 0 (the firmware's)."""
        return CrtpPacket(self.port, self.channel, bytes(payload))


def decode_packet(data: bytes) -> CrtpPacket:
    """The packet in one datagram.

    Raises:
        CrtpError: ``crtp_empty`` (no header byte) or ``crtp_oversize``
            (more than 30 payload bytes).
    """
    if not data:
        raise CrtpError("crtp_empty", "datagram of 0 bytes: expected a header byte")
    if len(data) > MAX_PAYLOAD + 1:
        raise CrtpError(
            "crtp_oversize",
            f"datagram of {len(data)} bytes: expected at most {MAX_PAYLOAD + 1}",
        )
    h = data[0]
    return CrtpPacket(h >> 4, h & 0x03, bytes(data[1:]), (h >> 2) & 0x03)
