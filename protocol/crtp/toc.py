"""Table of contents, protocol v2: the info and item replies, and the CRC.

Requests (channel 0 of the log and param ports): ``[3]`` info, ``[2, id
u16]`` item. Replies (crtp.md §4): info ``[3, n u16, crc u32]`` (the log
TOC appends the block and operation limits), item ``[2, id u16, type,
group NUL name NUL]``; the trailing NUL is mandatory (cflib drops the last
byte of a log item as the terminator). ``len(group) + len(name) <= 24``
keeps an item within 30 bytes, and a name holds no ``.``.

The CRC keys cflib's TOC cache (by CRC alone, not by port), so the log
and param TOCs must have different CRCs; the firmware chains a CRC-32
over each entry's type byte and name, and so does `toc_crc`.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterable
from dataclasses import dataclass

from protocol.crtp.errors import CrtpError
from protocol.crtp.ports import TocCommand

MAX_NAME_CHARS = 24
"""``len(group) + len(name)`` at most (the firmware asserts it)."""


@dataclass(frozen=True)
class TocEntry:
    """One TOC item: its id, type byte (flags included) and ``group.name``."""

    ident: int
    type_byte: int
    group: str
    name: str

    def __post_init__(self) -> None:
        for field, text in (("group", self.group), ("name", self.name)):
            if not text or "." in text or "\0" in text or not text.isascii():
                raise CrtpError(
                    "crtp_malformed",
                    f"TOC {field} {text!r}: expected non-empty ASCII without '.'",
                )
        if len(self.group) + len(self.name) > MAX_NAME_CHARS:
            raise CrtpError(
                "crtp_malformed",
                f"TOC name {self.complete_name!r}: expected group + name at most "
                f"{MAX_NAME_CHARS} characters",
            )
        if not 0 <= self.ident <= 0xFFFF or not 0 <= self.type_byte <= 0xFF:
            raise CrtpError(
                "crtp_malformed",
                f"TOC id {self.ident}, type {self.type_byte}: expected a u16 and a u8",
            )

    @property
    def complete_name(self) -> str:
        """``group.name``."""
        return f"{self.group}.{self.name}"


def toc_crc(entries: Iterable[TocEntry], seed: int = 0) -> int:
    """CRC-32 chained over every entry's type byte and ``group.name``."""
    crc = seed
    for e in entries:
        crc = zlib.crc32(bytes([e.type_byte]) + e.complete_name.encode(), crc)
    return crc


def info_reply(count: int, crc: int, tail: bytes = b"") -> bytes:
    """``[3, count u16, crc u32] + tail`` (the log TOC's tail: max blocks, ops)."""
    return struct.pack("<BHI", TocCommand.INFO_V2, count, crc) + tail


def item_reply(entry: TocEntry) -> bytes:
    """``[2, id u16, type, group NUL name NUL]``."""
    names = entry.group.encode() + b"\0" + entry.name.encode() + b"\0"
    return struct.pack("<BHB", TocCommand.ITEM_V2, entry.ident, entry.type_byte) + names


def decode_item_reply(payload: bytes) -> TocEntry:
    """The entry of an item reply (what cflib reads).

    Raises:
        CrtpError: ``crtp_malformed`` for a reply of another layout.
    """
    if len(payload) < 6 or payload[0] != TocCommand.ITEM_V2 or payload[-1] != 0:
        raise CrtpError(
            "crtp_malformed",
            f"TOC item reply {payload.hex()}: expected [2, id u16, type, "
            "group NUL name NUL]",
        )
    ident, type_byte = struct.unpack_from("<HB", payload, 1)
    parts = payload[4:-1].split(b"\0")
    if len(parts) != 2:
        raise CrtpError(
            "crtp_malformed",
            f"TOC item names {payload[4:]!r}: expected group NUL name NUL",
        )
    return TocEntry(ident, type_byte, parts[0].decode(), parts[1].decode())
