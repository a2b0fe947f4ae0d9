"""The vehicle's clock as the guidance process sees it.

Every telemetry message carries vehicle time (``time_boot_ms`` or
``time_usec`` since boot). The guidance loop runs on that clock, not on its
own wall clock, so it follows a vehicle emulated K times faster than real
time as well as a real one. Between messages the clock extrapolates with
the measured rate of vehicle time per wall second (a least-squares slope
over recent samples; the latest stamp anchors the offset).
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable

MIN_SPAN_S = 0.05
"""Wall time the stamps must span before their slope is trusted, s."""


class VehicleClockEstimate:
    """Vehicle time (s) now, from telemetry stamps and a wall clock."""

    def __init__(
        self, wall: Callable[[], float] = time.monotonic, window: int = 200
    ) -> None:
        self._wall = wall
        self._samples: deque[tuple[float, float]] = deque(maxlen=window)
        self._rate = 1.0
        self._latest = (0.0, 0.0)
        self._count = 0

    @property
    def synced(self) -> bool:
        """True once a stamp has been seen."""
        return bool(self._samples)

    @property
    def rate(self) -> float:
        """Vehicle seconds per wall second (1 in real time)."""
        return self._rate

    def observe(self, vehicle_t: float) -> None:
        """A telemetry stamp (s) just received."""
        wall = self._wall()
        if self._samples and vehicle_t < self._latest[1] - 1.0:
            self._samples.clear()  # the vehicle rebooted: start over
        if not self._samples or vehicle_t >= self._latest[1]:
            self._latest = (wall, vehicle_t)
        self._samples.append((wall, vehicle_t))
        self._count += 1
        if self._rate_due():
            self._rate = max(1e-3, self._slope())

    def _rate_due(self) -> bool:
        """Whether to refit the rate now.

        At every stamp while there are few (an accelerated vehicle must not
        be extrapolated at rate 1 for long), then at every 20th; only once
        the stamps span ``MIN_SPAN_S`` of wall time.
        """
        n = len(self._samples)
        if n < 3 or self._samples[-1][0] - self._samples[0][0] < MIN_SPAN_S:
            return False
        return n < 20 or self._count % 20 == 0

    def _slope(self) -> float:
        n = len(self._samples)
        mw = sum(w for w, _ in self._samples) / n
        mv = sum(v for _, v in self._samples) / n
        sww = sum((w - mw) ** 2 for w, _ in self._samples)
        swv = sum((w - mw) * (v - mv) for w, v in self._samples)
        return swv / sww if sww > 0 else self._rate

    def now(self) -> float:
        """Vehicle time now, s (the newest stamp extrapolated at ``rate``)."""
        if not self._samples:
            raise RuntimeError("vehicle clock: no telemetry stamp seen yet")
        wall, vehicle_t = self._latest
        return vehicle_t + (self._wall() - wall) * self._rate

    def wall_until(self, vehicle_t: float) -> float:
        """Wall seconds until the vehicle clock reaches ``vehicle_t`` (>= 0)."""
        return max(0.0, (vehicle_t - self.now()) / self._rate)
