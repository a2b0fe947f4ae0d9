"""The CRTP packet log: every packet of a CRTP link, both ways, with its time.

What the tlog is for MAVLink (``protocol.tlog``), for the Crazyflie's own
protocol: ``offboard fly --connect udp://... --tlog FILE`` writes one over
CRTP. The format (all integers big-endian, as the tlog's timestamp):

- the file starts with the 8 magic bytes `MAGIC` (``b"CRTPLOG1"``);
- then records, each ``time u64`` (UNIX time, µs, when the packet was seen
  on the client: cflib's ``packet_received`` / ``packet_sent``),
  ``direction u8`` (`RECEIVED` 0: from the vehicle, `SENT` 1: to it),
  ``length u8`` (1 ... 255), then ``length`` bytes: the header byte (port
  bits 7-4, link bits 3-2, channel bits 1-0; cflib holds received headers
  with the link bits set) and the payload (0 ... 30 bytes from a
  conforming vehicle).

Records are buffered and flushed at least every
`protocol.record_file.FLUSH_INTERVAL_S` (on a
write or `PacketLogWriter.flush_if_due`), so a killed writer loses at most
that much; `read_packet_log` reads every complete record and drops a torn
last one (a write cut short by the kill).
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path

from protocol.errors import ProtocolError
from protocol.record_file import RecordFile

MAGIC = b"CRTPLOG1"
"""The first 8 bytes of every CRTP packet log."""
RECEIVED = 0
"""Direction: a packet from the vehicle."""
SENT = 1
"""Direction: a packet to the vehicle."""
MAX_PACKET = 255
"""Longest packet a record holds, bytes (longer ones are cut: a conforming
vehicle sends 31 at most)."""

_RECORD = struct.Struct(">QBB")


@dataclass(frozen=True)
class LoggedPacket:
    """One record of a CRTP packet log.

    Attributes:
        unix_time_us: when the client saw it, µs since 1970.
        direction: `RECEIVED` or `SENT`.
        data: the header byte and the payload.
    """

    unix_time_us: int
    direction: int
    data: bytes

    @property
    def port(self) -> int:
        """CRTP port, 0 ... 15 (header bits 7-4)."""
        return self.data[0] >> 4

    @property
    def channel(self) -> int:
        """CRTP channel, 0 ... 3 (header bits 1-0)."""
        return self.data[0] & 0x03

    @property
    def payload(self) -> bytes:
        """The bytes after the header."""
        return self.data[1:]


class PacketLogWriter(RecordFile):
    """Write a CRTP packet log (a new file: an old one is replaced).

    Buffered and flushed as `protocol.record_file.RecordFile` says.

    Args:
        path: the file.

    Raises:
        ProtocolError: the file cannot be created.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        super().__init__(path, "wb", "CRTP packet log", header=MAGIC)

    def write(self, unix_time_us: int, direction: int, data: bytes) -> None:
        """Append one packet (cut to `MAX_PACKET` bytes); flush if due.

        Args:
            unix_time_us: when it was seen, µs since 1970.
            direction: `RECEIVED` or `SENT`.
            data: header byte and payload (at least the header).

        Raises:
            ProtocolError: the writer is closed, or no header byte.
        """
        if not data:
            raise ProtocolError("a CRTP packet of 0 bytes: expected a header byte")
        data = bytes(data[:MAX_PACKET])
        self._append(_RECORD.pack(unix_time_us, direction, len(data)) + data)


def read_packet_log(path: str | os.PathLike[str]) -> list[LoggedPacket]:
    """Every complete record of a CRTP packet log, in file order.

    A torn last record (the writer killed mid-write) is dropped; a file
    killed before its magic was written whole is an empty log.

    Raises:
        ProtocolError: not a CRTP packet log (no `MAGIC`), or a record
            with a direction other than 0 or 1, or of length 0.
        OSError: the file cannot be read.
    """
    raw = Path(path).read_bytes()
    if len(raw) < len(MAGIC) and MAGIC.startswith(raw):
        return []
    if not raw.startswith(MAGIC):
        raise ProtocolError(f"{path}: not a CRTP packet log (expected {MAGIC!r})")
    out: list[LoggedPacket] = []
    at = len(MAGIC)
    while at + _RECORD.size <= len(raw):
        stamp, direction, length = _RECORD.unpack_from(raw, at)
        end = at + _RECORD.size + length
        if direction not in (RECEIVED, SENT) or length == 0:
            raise ProtocolError(
                f"{path}: record at byte {at}: direction {direction}, length "
                f"{length}: expected direction 0 or 1 and length >= 1"
            )
        if end > len(raw):
            break  # torn by a kill
        out.append(LoggedPacket(stamp, direction, raw[at + _RECORD.size : end]))
        at = end
    return out
