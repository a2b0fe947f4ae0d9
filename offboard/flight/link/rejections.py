"""Input the runner refused, counted by reason and logged without flooding the log.

The codec (`protocol.codec`) already counts frames it cannot decode
(garbage, truncated, bad CRC, unknown ids, ...). This counts the frames
that decode but must not be believed (`offboard.flight.link.vehicle_state`): another
system's telemetry, non-finite or out-of-range fields, time stamps far
from the vehicle's clock, repeated motion-capture fixes. Reasons read
``"kind:MESSAGE"``, e.g. ``"non_finite:ATTITUDE"`` or
``"wrong_sysid:HEARTBEAT"``.

Logging is rate-limited per reason: the first rejection of a reason is
logged at once with its detail; later ones are only counted, and a line
with the count since the last line is logged at most every
``interval_s`` wall seconds, so a flood of hostile datagrams costs one log
line per reason per interval.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Mapping


class Rejections:
    """Counts of refused input by reason, with a rate-limited log.

    Attributes:
        counts: Rejections by reason since the start.
    """

    def __init__(
        self,
        log: Callable[[str], None] | None = None,
        interval_s: float = 5.0,
        wall: Callable[[], float] = time.monotonic,
    ) -> None:
        """Start counting.

        Args:
            log: Where the log lines go (the runner's progress); None: nowhere.
            interval_s: Shortest wall time between two lines of one reason, s.
            wall: The wall clock, s (tests pass their own).
        """
        self.counts: Counter[str] = Counter()
        self._log = log or (lambda _text: None)
        self._interval_s = interval_s
        self._wall = wall
        self._next_line: dict[str, float] = {}
        self._unlogged: Counter[str] = Counter()
        self._followed: dict[str, int] = {}

    def reject(self, reason: str, detail: str = "") -> None:
        """Count one rejection; log it if this reason has not been logged lately.

        Args:
            reason: ``"kind:MESSAGE"``.
            detail: What was wrong (field and value), for the first line.
        """
        self.counts[reason] += 1
        self._note(reason, 1, detail)

    def follow(self, prefix: str, counts: Mapping[str, int]) -> None:
        """Log growth of counts kept elsewhere (the codec's), same rate limit.

        Args:
            prefix: Put before each reason in the log, e.g. ``"decode:"``.
            counts: Cumulative counts by reason; not added to ``counts``.
        """
        for reason, n in counts.items():
            key = prefix + reason
            grown = n - self._followed.get(key, 0)
            if grown > 0:
                self._followed[key] = n
                self._note(key, grown, "a datagram the codec could not use")

    def _note(self, reason: str, n: int, detail: str) -> None:
        now = self._wall()
        due = self._next_line.get(reason)
        if due is None:
            self._next_line[reason] = now + self._interval_s
            self._log(f"rejected {reason}: {detail} (further ones counted)")
            n -= 1
        self._unlogged[reason] += n
        if due is not None and now >= due and self._unlogged[reason]:
            self._next_line[reason] = now + self._interval_s
            n, self._unlogged[reason] = self._unlogged[reason], 0
            self._log(f"rejected {reason}: {n} more since the last line")

    @property
    def total(self) -> int:
        """All rejections so far."""
        return sum(self.counts.values())

    def as_dict(self) -> dict[str, int]:
        """The counts, sorted by reason, JSON-ready."""
        return dict(sorted(self.counts.items()))
