"""Port 5, LOGGING: the log TOC (v2) and log blocks pushed on their period.

(crtp.md §3-§5; firmware ``log.c``.) Channel 0 serves the TOC: ``[3]`` ->
``[3, n u16, crc u32, 16, 128]`` (the block and operation limits appended
as the firmware does), ``[2, id u16]`` -> the item. Channel 1 takes the
block commands, each answered ``[cmd, block id, errno]``:

- CREATE_V2 ``[6, id, (type, var id u16)...]``: EEXIST for an id in use,
  ENOMEM past 16 blocks or 128 variables in all, ENOENT for an unknown
  variable (and for ``0xFFFF``, a raw memory address: there is no memory
  to read), E2BIG past 26 data bytes; a failed create leaves no block;
- APPEND_V2 ``[7, id, ...]``: the same checks on an existing block
  (ENOENT if none);
- START ``[3, id, period]`` (10 ms units; 0: one sample, as the firmware's
  single shot), START_V2 ``[8, id, period_ms u16]``, STOP ``[4, id]``,
  DELETE ``[2, id]``: ENOENT for an unknown block;
- RESET ``[5]``: every block deleted (cflib sends it at every connect);
- any other command: ENOEXEC.

A started block is pushed on channel 2 every period of vehicle time,
``[id, ts u24 ms since boot, values]``, each value converted to the
block's "fetch as" type (the low nibble of its type byte). Blocks are
dropped when the link has been silent for `LINK_TIMEOUT_S` (the firmware
drops them when its link reports "not connected"; cflib pings at 10 Hz).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket
from protocol.crtp.payloads import encode_log_data
from protocol.crtp.ports import Errno, LogChannel, LogCommand, Port, TocCommand
from protocol.crtp.toc import TocEntry, info_reply, item_reply, toc_crc
from protocol.crtp.types import ValueType, log_type, pack_value
from sitl.crtp.log_variables import LogInputs, LogVariable

MAX_BLOCKS = 16
MAX_OPS = 128
"""Variables in all blocks together, at most."""
MAX_BLOCK_BYTES = 26
"""Data bytes per block (``LogConfig.MAX_LEN``): id and timestamp take 4 of 30."""
PERIOD_UNIT_S = 0.01
"""START's period byte counts 10 ms."""
LINK_TIMEOUT_S = 2.0
"""Wall seconds of link silence after which every block is dropped."""
RAW_ADDRESS_ID = 0xFFFF
"""A variable id that means "a memory address follows" (not served)."""
LOG_CRC_SEED = 0x4C4F47
"""Seeds the log TOC's CRC, so it never equals the param TOC's."""


@dataclass
class _Block:
    """A log block: its variables with their wire types, and its schedule."""

    ops: list[tuple[LogVariable, ValueType]]
    period_s: float | None = None
    next_t: float = 0.0

    @property
    def size(self) -> int:
        return sum(t.size for _, t in self.ops)


class LogService:
    """The log TOC and the blocks of one vehicle."""

    def __init__(
        self, variables: Sequence[LogVariable], inputs: Callable[[float], LogInputs]
    ) -> None:
        """Serve ``variables`` (ids in order), read through ``inputs(now)``."""
        self.variables = tuple(variables)
        self.entries = tuple(
            TocEntry(k, v.vtype.code, v.group, v.name)
            for k, v in enumerate(self.variables)
        )
        self.crc = toc_crc(self.entries, LOG_CRC_SEED)
        self._inputs = inputs
        self.blocks: dict[int, _Block] = {}

    # ---- requests ---------------------------------------------------------

    def handle(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        """The replies to one LOGGING packet at vehicle time ``now`` (s).

        Raises:
            CrtpError: ``crtp_malformed``, ``crtp_unknown_id``,
                ``crtp_unknown_channel`` (the data channel is the vehicle's).
        """
        if pk.channel == LogChannel.TOC:
            return [pk.reply(self._toc(pk.payload))]
        if pk.channel == LogChannel.CONTROL:
            return [pk.reply(self._control(pk.payload, now))]
        raise CrtpError(
            "crtp_unknown_channel", f"log channel {pk.channel}: expected 0 or 1"
        )

    def _toc(self, payload: bytes) -> bytes:
        command = payload[0] if payload else None
        if command == TocCommand.INFO_V2:
            return info_reply(len(self.entries), self.crc, bytes([MAX_BLOCKS, MAX_OPS]))
        if command == TocCommand.ITEM_V2 and len(payload) == 3:
            ident = struct.unpack_from("<H", payload, 1)[0]
            if ident < len(self.entries):
                return item_reply(self.entries[ident])
            raise CrtpError("crtp_unknown_id", f"log TOC id {ident}: no such variable")
        raise CrtpError(
            "crtp_malformed",
            f"log TOC request {payload.hex()}: expected [3] or [2, id u16]",
        )

    def _control(self, payload: bytes, now: float) -> bytes:
        if not payload:
            text = "empty log control packet: expected a command"
            raise CrtpError("crtp_malformed", text)
        command, ident = payload[0], payload[1] if len(payload) > 1 else 0
        if command == LogCommand.RESET:
            self.blocks.clear()
            status = Errno.OK
        elif len(payload) < 2:
            status = Errno.ENOEXEC
        elif command == LogCommand.CREATE_V2:
            status = self._create(ident, payload[2:])
        elif command == LogCommand.APPEND_V2:
            status = self._append(ident, payload[2:])
        elif command == LogCommand.START and len(payload) == 3:
            status = self._start(ident, payload[2] * PERIOD_UNIT_S, now)
        elif command == LogCommand.START_V2 and len(payload) == 4:
            period_ms = struct.unpack_from("<H", payload, 2)[0]
            status = self._start(ident, period_ms * 1e-3, now)
        elif command == LogCommand.STOP:
            status = self._stop(ident)
        elif command == LogCommand.DELETE:
            status = Errno.OK if self.blocks.pop(ident, None) else Errno.ENOENT
        else:
            status = Errno.ENOEXEC
        return bytes([command, ident, status])

    def _create(self, ident: int, ops: bytes) -> Errno:
        if ident in self.blocks:
            return Errno.EEXIST
        if len(self.blocks) >= MAX_BLOCKS:
            return Errno.ENOMEM
        block = _Block([])
        status = self._add_ops(block, ops, self._ops_in_use())
        if status == Errno.OK:
            self.blocks[ident] = block
        return status

    def _append(self, ident: int, ops: bytes) -> Errno:
        block = self.blocks.get(ident)
        if block is None:
            return Errno.ENOENT
        trial = _Block(list(block.ops), block.period_s, block.next_t)
        status = self._add_ops(trial, ops, self._ops_in_use() - len(block.ops))
        if status == Errno.OK:
            block.ops = trial.ops
        return status

    def _ops_in_use(self) -> int:
        return sum(len(b.ops) for b in self.blocks.values())

    def _add_ops(self, block: _Block, ops: bytes, in_other_blocks: int) -> Errno:
        if len(ops) % 3:
            return Errno.ENOEXEC
        for k in range(0, len(ops), 3):
            type_byte, var_id = ops[k], struct.unpack_from("<H", ops, k + 1)[0]
            if var_id == RAW_ADDRESS_ID or var_id >= len(self.variables):
                return Errno.ENOENT
            try:
                wire = log_type(type_byte)
            except CrtpError:
                return Errno.ENOENT
            if block.size + wire.size > MAX_BLOCK_BYTES:
                return Errno.E2BIG
            if in_other_blocks + len(block.ops) >= MAX_OPS:
                return Errno.ENOMEM
            block.ops.append((self.variables[var_id], wire))
        return Errno.OK

    def _start(self, ident: int, period_s: float, now: float) -> Errno:
        block = self.blocks.get(ident)
        if block is None:
            return Errno.ENOENT
        block.period_s = period_s
        block.next_t = now + period_s
        return Errno.OK

    def _stop(self, ident: int) -> Errno:
        block = self.blocks.get(ident)
        if block is None:
            return Errno.ENOENT
        block.period_s = None
        return Errno.OK

    # ---- pushing ----------------------------------------------------------

    def next_event(self) -> float:
        """Vehicle time of the next sample of any block (inf if none runs)."""
        times = [b.next_t for b in self.blocks.values() if b.period_s is not None]
        return min(times, default=float("inf"))

    def due(self, now: float, link_silence_s: float) -> list[CrtpPacket]:
        """The data packets due at vehicle time ``now`` (s).

        Args:
            now: vehicle time, s.
            link_silence_s: wall seconds since the client's last datagram;
                past `LINK_TIMEOUT_S` every block is dropped.
        """
        if link_silence_s > LINK_TIMEOUT_S:
            self.blocks.clear()
            return []
        due = [
            (ident, b)
            for ident, b in self.blocks.items()
            if b.period_s is not None and b.next_t <= now + 1e-9
        ]
        if not due:
            return []
        inputs = self._inputs(now)
        t_ms = int(now * 1000.0 + 1e-6)
        out = []
        for ident, b in due:
            values = b"".join(pack_value(t, v.read(inputs)) for v, t in b.ops)
            out.append(CrtpPacket(Port.LOGGING, LogChannel.DATA,
                                  encode_log_data(ident, t_ms, values)))  # fmt: skip
            if b.period_s == 0.0:
                b.period_s = None  # a single shot
            else:
                nxt = b.next_t + b.period_s
                b.next_t = nxt if nxt > now else now + b.period_s
        return out
