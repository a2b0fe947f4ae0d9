"""A common mission start for several vehicles flown by several runners.

Every vehicle of a swarm takes off on its own (their connections, arming
and take-off plans differ), then hovers at its mission start in a ``wait``
segment. Each runner tells the gate when its vehicle is there; once all
have arrived the gate fixes one start instant, ``lead_s`` wall seconds
after the last arrival, and every runner ends its wait at that instant, so
the missions (planned jointly on one time grid) start together.

The instant is kept in wall time (``time.monotonic``, one machine), and each
runner converts it to its own vehicle's clock with that clock's measured
rate, so vehicles with different clocks (separate emulators, real vehicles)
start together as well as vehicles of one emulator.

The wait itself is a segment of the flight plan
(`offboard.flight_plan.start_wait`): `StartGate.step` ends it.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import time
from collections.abc import Sequence

import numpy as np

from offboard.flight_plan import FlightPlan, release_wait

ARRIVED_M = 0.1
"""A vehicle has arrived when its estimate is this close to its start, m."""


class StartGate:
    """Process- and thread-safe: every member arrives; then one common start.

    The state lives in shared memory of a ``fork`` multiprocessing context,
    so runners in forked processes (`offboard.swarm.runner`) and in threads
    share one gate. Create it before forking.
    """

    def __init__(self, names: Sequence[str], lead_s: float = 0.3):
        ctx = mp.get_context("fork")
        self.names = tuple(names)
        self.lead_s = lead_s
        self._index = {n: k for k, n in enumerate(self.names)}
        self._arrived = ctx.RawArray("d", [math.nan] * len(self.names))
        self._start_wall = ctx.RawValue("d", math.nan)
        self._lock = ctx.Lock()
        self._released: set[str] = set()  # per process: its own runners

    def arrive(self, name: str) -> None:
        """``name``'s vehicle hovers at its start (repeat calls are harmless)."""
        k = self._index[name]
        with self._lock:
            if not math.isnan(self._arrived[k]):
                return
            self._arrived[k] = time.monotonic()
            walls = list(self._arrived)
            if not any(math.isnan(w) for w in walls):
                self._start_wall.value = max(walls) + self.lead_s

    @property
    def arrived(self) -> tuple[str, ...]:
        """The names that have arrived, in order of arrival."""
        with self._lock:
            walls = list(self._arrived)
        done = [(w, n) for w, n in zip(walls, self.names, strict=True) if w == w]
        return tuple(n for _, n in sorted(done))

    @property
    def start_wall(self) -> float | None:
        """The common start (``time.monotonic`` s), once everyone has arrived."""
        with self._lock:
            start = self._start_wall.value
        return None if math.isnan(start) else start

    def step(
        self,
        name: str,
        flight: FlightPlan,
        ft: float,
        position_world,
        clock_rate: float,
    ) -> FlightPlan | None:
        """One runner tick at flight time ``ft``: the released flight, or None.

        The flight is released once (later calls for ``name`` return None).

        Args:
            name: the runner's vehicle.
            flight: its flight (with a ``wait`` segment, `hold_at_start`).
            ft: flight time now, vehicle s.
            position_world: the vehicle's estimated position, m.
            clock_rate: vehicle seconds per wall second.
        """
        wait = flight.segment("wait")
        if (
            name in self._released
            or wait is None
            or not wait.start_t <= ft < wait.end_t
        ):
            return None
        if np.linalg.norm(np.asarray(position_world) - wait.hold_position) < ARRIVED_M:
            self.arrive(name)
        start = self.start_wall
        if start is None:
            return None
        at = ft + max(0.0, start - time.monotonic()) * clock_rate
        self._released.add(name)
        return release_wait(flight, at)
