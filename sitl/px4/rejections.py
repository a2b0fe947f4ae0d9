"""What the emulator refused, counted by reason and reported without flooding.

Two counters feed it: the codec's (``protocol.codec``: bytes that are not
an acceptable frame) and the server's (``sitl.px4.server``: frames that
decode but must not act: another system id, a NaN setpoint, a command with
non-finite parameters, ...). Nothing here changes what is refused; it
makes the refusals visible from outside without new protocol:

- the first time a reason occurs: one stderr line and one STATUSTEXT
  naming it and what it means;
- then, while the counts grow, at most one summary every ``period_s`` of
  vehicle time (stderr and STATUSTEXT): ``rejected: bad_crc=12 garbage=3``;
- at exit, a final summary on stderr (`summary`).

Reasons in ``QUIET`` (traffic for another vehicle, our own echo, messages
we do not implement) are normal on a shared network: they are counted and
appear in the summaries, but never trigger a report themselves.
"""

from __future__ import annotations

from collections.abc import Mapping

REASONS = {
    "garbage": "bytes outside any MAVLink frame",
    "truncated": "a frame cut short by the end of its datagram",
    "bad_crc": "a frame with a wrong checksum",
    "bad_flags": "a frame with unknown incompat_flags",
    "bad_length": "a frame of the wrong length",
    "unsigned": "an unsigned frame (signing is required)",
    "bad_signature": "a frame signed with another key",
    "old_timestamp": "a replayed or stale signed frame",
    "unknown_id": "a message id the dialect does not know",
    "malformed": "a payload that does not decode",
    "internal_error": "a frame the decoder failed on",
    "other_system": "a message for another system id",
    "own_system": "a message claiming to come from this vehicle",
    "unknown_message": "a message the vehicle does not handle",
    "setpoint": "an attitude setpoint out of range",
    "bad_command": "a command with non-finite or out-of-range parameters",
    "bad_param": "a PARAM_SET with a non-finite value",
}
"""Every reason counted, and what it means (unknown reasons are reported too)."""

QUIET = frozenset({"other_system", "own_system", "unknown_message"})
"""Counted, but not worth a report on their own."""

SUMMARY_PERIOD_S = 5.0
"""Shortest vehicle time between two summaries [s]."""


def summary(counts: Mapping[str, int]) -> str:
    """``reason=count`` pairs, largest first, e.g. ``bad_crc=12 garbage=3``."""
    items = sorted(
        ((n, r) for r, n in counts.items() if n), key=lambda x: (-x[0], x[1])
    )
    return " ".join(f"{reason}={n}" for n, reason in items) or "nothing"


class RejectionLog:
    """Decides what to report about the rejection counters, and when."""

    def __init__(
        self,
        period_s: float = SUMMARY_PERIOD_S,
        reasons: Mapping[str, str] = REASONS,
    ):
        """Start with nothing reported.

        Args:
            period_s: Shortest vehicle time between two summaries [s].
            reasons: What each counted reason means (MAVLink's by default;
                the runner adds CRTP's).
        """
        self.period_s = period_s
        self.reasons = dict(reasons)
        self._seen: set[str] = set()
        self._total = 0
        self._reported_total = 0
        self._next_summary = 0.0

    def update(self, now: float, *counters: Mapping[str, int]) -> list[str]:
        """Texts to log and send at vehicle time ``now`` [s] (usually none).

        Args:
            now: Vehicle time [s].
            counters: The rejection counters (reason -> count), merged here.
        """
        total = sum(n for c in counters for r, n in c.items() if r not in QUIET)
        if total == self._total and not (
            total > self._reported_total and now >= self._next_summary
        ):
            return []
        self._total = total
        merged: dict[str, int] = {}
        for c in counters:
            for reason, n in c.items():
                merged[reason] = merged.get(reason, 0) + n
        texts = [
            f"rejected {reason}: {self.reasons.get(reason, 'see the log')}"
            for reason in sorted(merged.keys() - self._seen - QUIET)
            if merged[reason]
        ]
        self._seen.update(r for r, n in merged.items() if n and r not in QUIET)
        if texts:
            self._next_summary = max(self._next_summary, now + self.period_s)
            self._reported_total = total
        elif total > self._reported_total and now >= self._next_summary:
            texts.append(f"rejected: {summary(merged)}")
            self._next_summary = now + self.period_s
            self._reported_total = total
        return texts
