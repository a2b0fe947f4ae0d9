"""A log file of timestamped records, buffered and flushed on a short clock.

The MAVLink tlog (`protocol.tlog`) and the CRTP packet log
(`protocol.crtp.packet_log`) share it: records are buffered and flushed
when a write finds the last flush at least `FLUSH_INTERVAL_S` old, on
`RecordFile.flush_if_due` (a link's receive calls it, so an idle link
flushes too) and on `RecordFile.close`, so a killed writer loses at most
about that much.
"""

import os
import time
from types import TracebackType
from typing import BinaryIO, Self

from protocol.errors import ProtocolError

FLUSH_INTERVAL_S = 0.25
"""Longest time a written record may stay in the write buffer, s."""


class RecordFile:
    """An open log file that counts and flushes its records.

    Args:
        path: the file.
        mode: ``"ab"`` to append, ``"wb"`` to replace.
        what: the kind of log, for messages ("tlog", "CRTP packet log").
        header: bytes written (and flushed) first, before any record.

    Raises:
        ProtocolError: the file cannot be opened.
    """

    def __init__(
        self, path: str | os.PathLike[str], mode: str, what: str, header: bytes = b""
    ) -> None:
        self._what = f"{what} {os.fspath(path)}"
        try:
            self._file: BinaryIO | None = open(path, mode)
        except OSError as exc:
            raise ProtocolError(f"cannot open {what} {path}: {exc}") from exc
        if header:
            self._file.write(header)
            self._file.flush()
        self._last_flush = time.monotonic()
        self.records = 0

    def _append(self, record: bytes) -> None:
        """Write one record; flush if due.

        Raises:
            ProtocolError: the file is closed.
        """
        if self._file is None:
            raise ProtocolError(f"{self._what} is closed")
        self._file.write(record)
        self.records += 1
        self.flush_if_due()

    def flush_if_due(self) -> None:
        """Flush if the last flush is at least `FLUSH_INTERVAL_S` old."""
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
