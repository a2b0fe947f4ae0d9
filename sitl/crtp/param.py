r"""Port 2, PARAM: the param TOC (v2), read, write, set by name.

(crtp.md §3-§4; firmware ``param_logic.c``.)

- 2:0 TOC: ``[3]`` -> ``[3, n u16, crc u32]``, ``[2, id u16]`` -> the item
  (type byte with 0x40 for read-only; the extended flag is never set);
- 2:1 read ``[id u16]`` -> ``[id u16, 0, value]``, exactly the type's size
  (an unknown id: ``[id u16, ENOENT]``, as the firmware);
- 2:2 write ``[id u16, value]``: applied and echoed unchanged (cflib caches
  the echo). A read-only parameter gets no answer (the firmware's; cflib
  never writes one). A value the emulator cannot honour (`sitl.crtp.
  param_table`) is **refused**: the reply carries the unchanged value, so
  cflib's cache and callbacks show what the vehicle really has, and a
  console line (port 0) says why;
- 2:3 misc ``[0, group\\0name\\0, type, value]`` (set by name): ``[0,
  group\\0name\\0, errno]`` (0; ENOENT unknown, EACCES read-only, EINVAL a
  wrong type or a refused value), then ``[1, id u16, value]`` (value
  updated) on success. Other misc commands (persistence, defaults,
  extended types) are not served.
"""

from __future__ import annotations

import struct

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket
from protocol.crtp.ports import Errno, ParamChannel, ParamMisc, TocCommand
from protocol.crtp.toc import TocEntry, info_reply, item_reply, toc_crc
from protocol.crtp.types import pack_value, param_type, unpack_value
from sitl.crtp.console import console_packets
from sitl.crtp.param_table import ParamEntry
from sitl.crtp.refusal import Refused

PARAM_CRC_SEED = 0x504152
"""Seeds the param TOC's CRC, so it never equals the log TOC's."""


class ParamService:
    """The parameter TOC and values of one vehicle."""

    def __init__(self, entries: tuple[ParamEntry, ...]) -> None:
        """Serve ``entries`` (ids in order)."""
        if not entries:
            raise ValueError("param entries = (): cflib needs at least one parameter")
        self.params = entries
        self.entries = tuple(
            TocEntry(k, p.type_byte, p.group, p.name) for k, p in enumerate(entries)
        )
        self.crc = toc_crc(self.entries, PARAM_CRC_SEED)
        self._ids = {p.complete_name: k for k, p in enumerate(entries)}

    def handle(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        """The replies to one PARAM packet.

        Raises:
            CrtpError: dropped (``crtp_malformed``, ``crtp_unknown_id``,
                ``crtp_param_read_only``, ``crtp_unsupported``).
            Refused: answered but refused (``crtp_param_refused``).
        """
        p = pk.payload
        if pk.channel == ParamChannel.TOC:
            return [pk.reply(self._toc(p))]
        if pk.channel == ParamChannel.READ:
            ident = self._ident(p[:2], "read")
            if len(p) != 2:
                text = f"param read {p.hex()}: expected [id u16]"
                raise CrtpError("crtp_malformed", text)
            if ident >= len(self.params):
                return [pk.reply(p + bytes([Errno.ENOENT]))]
            return [pk.reply(p + bytes([Errno.OK]) + self._value(ident))]
        if pk.channel == ParamChannel.WRITE:
            return self._write(pk)
        return self._misc(pk)

    def _toc(self, payload: bytes) -> bytes:
        command = payload[0] if payload else None
        if command == TocCommand.INFO_V2:
            return info_reply(len(self.entries), self.crc)
        if command == TocCommand.ITEM_V2 and len(payload) == 3:
            ident = struct.unpack_from("<H", payload, 1)[0]
            if ident < len(self.entries):
                return item_reply(self.entries[ident])
            text = f"param TOC id {ident}: no such parameter"
            raise CrtpError("crtp_unknown_id", text)
        raise CrtpError(
            "crtp_malformed",
            f"param TOC request {payload.hex()}: expected [3] or [2, id u16]",
        )

    @staticmethod
    def _ident(data: bytes, what: str) -> int:
        if len(data) < 2:
            text = f"param {what} {data.hex()}: expected an id u16"
            raise CrtpError("crtp_malformed", text)
        return struct.unpack_from("<H", data)[0]

    def _value(self, ident: int) -> bytes:
        entry = self.params[ident]
        return pack_value(entry.vtype, entry.read())

    def _write(self, pk: CrtpPacket) -> list[CrtpPacket]:
        ident = self._ident(pk.payload, "write")
        if ident >= len(self.params):
            text = f"param write id {ident}: no such parameter"
            raise CrtpError("crtp_unknown_id", text)
        entry = self.params[ident]
        value = unpack_value(entry.vtype, pk.payload[2:])
        if entry.write is None:
            raise CrtpError(
                "crtp_param_read_only", f"{entry.complete_name} is read-only"
            )
        why = entry.write(value)
        if why is None:
            return [pk.reply(pk.payload)]
        text = f"sitl: {entry.complete_name} = {why}; refused"
        unchanged = pk.reply(pk.payload[:2] + self._value(ident))
        raise Refused("crtp_param_refused", text, [unchanged, *console_packets(text)])

    def _misc(self, pk: CrtpPacket) -> list[CrtpPacket]:
        p = pk.payload
        if not p or p[0] != ParamMisc.SET_BY_NAME:
            command = p[0] if p else None
            text = f"param misc command {command}: not served"
            raise CrtpError("crtp_unsupported", text)
        parts = p[1:].split(b"\0", 2)
        if len(parts) != 3 or not parts[2]:
            raise CrtpError(
                "crtp_malformed",
                f"set by name {p.hex()}: expected [0, group NUL name NUL, type, value]",
            )
        names = p[1 : 1 + len(parts[0]) + len(parts[1]) + 2]
        type_byte, raw = parts[2][0], parts[2][1:]
        group, short = (part.decode(errors="replace") for part in parts[:2])
        name = f"{group}.{short}"
        ident = self._ids.get(name)
        status = self._set_by_name(ident, type_byte, raw)
        replies = [pk.reply(bytes([ParamMisc.SET_BY_NAME]) + names + bytes([status]))]
        if status == Errno.OK:
            head = struct.pack("<BH", ParamMisc.VALUE_UPDATED, ident)
            return replies + [pk.reply(head + self._value(ident))]
        if status == Errno.EINVAL:
            text = f"sitl: set {name} by name refused"
            raise Refused("crtp_param_refused", text, replies + console_packets(text))
        return replies

    def _set_by_name(self, ident: int | None, type_byte: int, raw: bytes) -> Errno:
        if ident is None:
            return Errno.ENOENT
        entry = self.params[ident]
        if entry.write is None:
            return Errno.EACCES
        try:
            wire = param_type(type_byte)
            value = unpack_value(wire, raw)
        except CrtpError:
            return Errno.EINVAL
        if wire != entry.vtype:
            return Errno.EINVAL
        return Errno.OK if entry.write(value) is None else Errno.EINVAL
