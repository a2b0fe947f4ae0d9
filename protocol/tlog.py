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
from types import TracebackType
from typing import BinaryIO, Self

from protocol.errors import ProtocolError

FLUSH_INTERVAL_S = 0.25
"""Longest time a written record may stay in the write buffer [s]."""

_TIMESTAMP = struct.Struct(">Q")


class TlogWriter:
    """Append frames to a tlog file.

    Records are buffered and flushed when a write finds the last flush at
    least ``FLUSH_INTERVAL_S`` old, on ``flush_if_due()`` (``UdpLink.recv``
    calls it, so an idle link flushes too) and on ``close()``.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        """Open (or create) ``path`` for appending.

        Args:
            path: The tlog file.

        Raises:
            ProtocolError: The file cannot be opened.
        """
        self.path = os.fspath(path)
        try:
            self._file: BinaryIO | None = open(self.path, "ab")
        except OSError as exc:
            raise ProtocolError(f"cannot open tlog {self.path}: {exc}") from exc
        self._last_flush = time.monotonic()
        self.records = 0

    def write(self, frame: bytes, unix_time_us: int | None = None) -> None:
        """Append one frame.

        Args:
            frame: One complete MAVLink frame.
            unix_time_us: Record timestamp [µs since 1970]; now if None.

        Raises:
            ProtocolError: The writer is closed.
        """
        if self._file is None:
            raise ProtocolError(f"tlog {self.path} is closed")
        stamp = time.time_ns() // 1000 if unix_time_us is None else unix_time_us
        self._file.write(_TIMESTAMP.pack(stamp) + bytes(frame))
        self.records += 1
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """Flush if the last flush is at least ``FLUSH_INTERVAL_S`` old."""
        if time.monotonic() - self._last_flush >= FLUSH_INTERVAL_S:
            self.flush()

    def flush(self) -> None:
        """Hand every buffered record to the operating system."""
        if self._file is not None:
            self._file.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Flush and close the file; idempotent."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
