"""Vehicle time against wall time: real time or K times faster.

The vehicle runs on its own clock, ``t`` s since boot, which every
timestamp it sends uses (``time_boot_ms``, ``time_usec``), so a guidance
process follows vehicle time, never its own wall clock. In real time
``speed = 1``; with ``speed = K`` vehicle time runs K times faster than
wall time. `due` says how far the vehicle should have advanced by now.
"""

from __future__ import annotations

import time
from collections.abc import Callable


class VehicleClock:
    """Maps a monotonic wall clock onto vehicle time at ``speed``."""

    def __init__(self, speed: float = 1.0, wall: Callable[[], float] = time.monotonic):
        if not speed > 0:
            raise ValueError(f"speed = {speed!r}: expected a factor > 0")
        self.speed = speed
        self._wall = wall
        self._wall0 = wall()

    def due(self) -> float:
        """Vehicle time (s) that should have elapsed by now."""
        return (self._wall() - self._wall0) * self.speed

    def wall_until(self, vehicle_t: float) -> float:
        """Wall seconds from now until vehicle time ``vehicle_t`` is due (>= 0)."""
        return max(0.0, (vehicle_t - self.due()) / self.speed)
