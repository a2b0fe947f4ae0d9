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

`hold_at_start` and `release_wait` edit a `FlightPlan`: the former inserts
the wait (a hold at the mission's start, ``WAIT_MAX_S`` long) before the
mission, the latter ends it at a given flight time and moves the later
segments up.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import time
from collections.abc import Sequence

import numpy as np

from offboard.flight_plan import FlightPlan, Segment

WAIT_MAX_S = 120.0
"""Longest wait at the start, vehicle s (the swarm runner gives up sooner)."""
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


def hold_at_start(flight: FlightPlan, mission_start_world: np.ndarray) -> FlightPlan:
    """``flight`` with a ``wait`` (`WAIT_MAX_S`) at the start, before the mission."""
    out: list[Segment] = []
    shift = 0.0
    for s in flight.segments:
        if s.name == "mission":
            start = np.asarray(mission_start_world, float).copy()
            out.append(
                Segment("wait", s.start_t, WAIT_MAX_S, None, hold_position=start)
            )
            shift = WAIT_MAX_S
        out.append(dataclasses.replace(s, start_t=s.start_t + shift))
    return FlightPlan(tuple(out), flight.gravity)


def release_wait(flight: FlightPlan, end_ft: float) -> FlightPlan:
    """``flight`` with its ``wait`` ending at flight time ``end_ft`` (s)."""
    wait = flight.segment("wait")
    assert wait is not None
    end_ft = min(max(end_ft, wait.start_t), wait.end_t)
    shift = end_ft - wait.end_t
    out = []
    for s in flight.segments:
        if s.name == "wait":
            out.append(dataclasses.replace(s, duration=end_ft - s.start_t))
        elif s.start_t >= wait.end_t:
            out.append(dataclasses.replace(s, start_t=s.start_t + shift))
        else:
            out.append(s)
    return FlightPlan(tuple(out), flight.gravity)
