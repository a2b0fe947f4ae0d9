"""What the machine did to a flight test that failed: stalls, steal, load.

Flight tests fly the SITL accelerated, so a stall of the test process (or
of the whole machine) of a few hundred ms is seconds of vehicle time with
no setpoint; a timing failure then says nothing about the code. For each
failed flight test, `tests/conftest.py` adds a report section with what
`StallWatch` saw over the test's call: this process's stalls (a thread
that sleeps 20 ms at a time and notes every wake-up more than 100 ms
late: the GIL held, or the process not scheduled), the CPU time the
hypervisor stole from this VM (``/proc/stat`` steal), and the load.
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque

TICK_S = 0.02
"""The watch thread's sleep, s (50 wake-ups a second: no load worth naming)."""
STALL_S = 0.1
"""A wake-up this much later than due is a stall, s."""


def steal_s() -> float | None:
    """CPU seconds stolen from this machine so far (all CPUs), or None."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


class StallWatch:
    """A daemon thread noting this process's stalls (monotonic start, length s)."""

    def __init__(self, keep: int = 10_000):
        self.stalls: deque[tuple[float, float]] = deque(maxlen=keep)
        self._thread = threading.Thread(
            target=self._run, name="stall-watch", daemon=True
        )
        self._thread.start()

    def _run(self) -> None:
        due = time.monotonic() + TICK_S
        while True:
            time.sleep(max(0.0, due - time.monotonic()))
            now = time.monotonic()
            if now - due > STALL_S:
                self.stalls.append((due, now - due))
            due = now + TICK_S

    def between(self, start: float, end: float) -> list[tuple[float, float]]:
        """The stalls that began in [start, end] (monotonic s)."""
        return [(t, d) for t, d in list(self.stalls) if start <= t <= end]

    def report(self, start: float, end: float, steal_at_start: float | None) -> str:
        """The report section's text for a call from ``start`` to ``end``."""
        stalls = self.between(start, end)
        worst = sorted(stalls, key=lambda s: -s[1])[:5]
        listed = ", ".join(f"{1e3 * d:.0f} ms at +{t - start:.1f} s" for t, d in worst)
        steal_now = steal_s()
        steal = (
            f"{steal_now - steal_at_start:.2f} s"
            if steal_now is not None and steal_at_start is not None
            else "unknown"
        )
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
        return (
            f"call {end - start:.1f} s; this process stalled {len(stalls)} times "
            f"over {1e3 * STALL_S:.0f} ms (worst: {listed or 'none'}); CPU stolen "
            f"by the hypervisor {steal}; load average {load}"
        )
