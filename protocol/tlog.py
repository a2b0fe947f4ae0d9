"""Telemetry logs (``.tlog``) as pymavlink and ground stations read them.

A tlog is a sequence of records, each an 8-byte big-endian UNIX timestamp in
microseconds followed by one raw MAVLink frame; it has no direction field,
so both directions of a link go into one file. Read one back with
``python -m pymavlink.tools.mavlogdump x.tlog`` (also installed as the
``mavlogdump.py`` script) or ``mavutil.mavlink_connection("x.tlog")``.
"""

import os
import struct
import time

from protocol.record_file import FLUSH_INTERVAL_S, RecordFile

__all__ = ["FLUSH_INTERVAL_S", "TlogWriter"]

_TIMESTAMP = struct.Struct(">Q")


class TlogWriter(RecordFile):
    """Append frames to a tlog file.

    Records are buffered and flushed as `protocol.record_file.RecordFile`
    says: when a write finds the last flush at least ``FLUSH_INTERVAL_S``
    old, on ``flush_if_due()`` (``UdpLink.recv`` calls it, so an idle link
    flushes too) and on ``close()``.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        """Open (or create) ``path`` for appending.

        Args:
            path: The tlog file.

        Raises:
            ProtocolError: The file cannot be opened.
        """
        self.path = os.fspath(path)
        super().__init__(self.path, "ab", "tlog")

    def write(self, frame: bytes, unix_time_us: int | None = None) -> None:
        """Append one frame.

        Args:
            frame: One complete MAVLink frame.
            unix_time_us: Record timestamp [µs since 1970]; now if None.

        Raises:
            ProtocolError: The writer is closed.
        """
        stamp = time.time_ns() // 1000 if unix_time_us is None else unix_time_us
        self._append(_TIMESTAMP.pack(stamp) + bytes(frame))
