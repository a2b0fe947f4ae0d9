"""How close the vehicles of a swarm came to each other in flight.

Every runner reports, each setpoint tick, its vehicle time, the segment it
flies and the estimated position (the motion-capture estimate the vehicle
streams, fused by the runner's filter); the swarm runner stamps it with the
wall clock (`Tracks`; ``time.monotonic`` is one clock for every process
of the machine). Vehicles may run on different clocks (separate
emulators, real vehicles), so each vehicle's vehicle time is mapped onto
the shared wall clock by a least-squares line ``wall = a + b t`` (the
wall stamps jitter with process scheduling; the vehicle time of the
estimate does not) and from there onto the first vehicle's clock, so
times and durations are vehicle seconds; all positions are interpolated
onto one grid.

`separation` gives the minimum distance between any two vehicle centres
over the window where every vehicle flies its ``mission`` segment (what
the joint planner guarantees) and over the whole time all are airborne.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

GRID_S = 0.005
"""Spacing of the common time grid, s."""
AIRBORNE = ("wait", "mission", "hold")
"""Segments in which every vehicle is at flight altitude."""


class Tracks:
    """Thread-safe per-vehicle samples: wall s, vehicle s, segment, position m."""

    def __init__(self, names: Sequence[str]):
        self.names = tuple(names)
        self._rows: dict[str, list[tuple[float, float, str, np.ndarray]]] = {
            n: [] for n in self.names
        }
        self._lock = threading.Lock()

    def add(
        self,
        name: str,
        t: float,
        segment: str,
        position_world,
        wall: float | None = None,
    ) -> None:
        """One tick of ``name`` (the `offboard.flight.member.TickCallback`).

        ``wall`` is the wall time of the sample (default: now, ``time.monotonic``).
        """
        wall = time.monotonic() if wall is None else wall
        row = (wall, float(t), segment, np.array(position_world, float))
        with self._lock:
            self._rows[name].append(row)

    def rows(self, name: str) -> list[tuple[float, float, str, np.ndarray]]:
        """``name``'s samples so far (to send from a runner process)."""
        with self._lock:
            return list(self._rows[name])

    def extend(self, name: str, rows) -> None:
        """Add samples of ``name`` recorded elsewhere (a runner process)."""
        with self._lock:
            self._rows[name] += list(rows)

    def _wall_fit(self, name: str) -> tuple[float, float] | None:
        """``(a, b)`` of ``wall = a + b t`` for ``name``'s vehicle time t."""
        with self._lock:
            rows = list(self._rows[name])
        if len(rows) < 2:
            return None
        b, a = np.polyfit([r[1] for r in rows], [r[0] for r in rows], 1)
        return float(a), float(b)

    def series(self, name: str) -> tuple[np.ndarray, list[str], np.ndarray]:
        """``name``'s samples: common-clock times (s), segments, positions (m).

        The common clock is the first vehicle's vehicle time.
        """
        with self._lock:
            rows = list(self._rows[name])
        own, ref = self._wall_fit(name), self._wall_fit(self.names[0])
        if own is None or ref is None:
            return np.zeros(0), [], np.zeros((0, 3))
        wall = own[0] + own[1] * np.array([r[1] for r in rows])
        times = (wall - ref[0]) / ref[1]
        return times, [r[2] for r in rows], np.stack([r[3] for r in rows])


@dataclass(frozen=True)
class Separation:
    """The closest approach of two vehicles in a time window (common clock, s)."""

    min_m: float
    pair: tuple[str, str] | None
    at_s: float
    window_s: float

    def as_dict(self, t0: float = 0.0) -> dict[str, object]:
        """JSON-ready; times relative to ``t0``."""
        return {
            "min_m": self.min_m,
            "pair": list(self.pair) if self.pair else None,
            "at_s": self.at_s - t0 if math.isfinite(self.at_s) else math.nan,
            "window_s": self.window_s,
        }


NONE = Separation(math.nan, None, math.nan, 0.0)


def _window(series, segments: Sequence[str]) -> tuple[float, float]:
    """The interval in which every vehicle flies one of ``segments``."""
    lo, hi = -math.inf, math.inf
    for times, segs, _ in series:
        inside = [k for k, s in enumerate(segs) if s in segments]
        if not inside:
            return math.nan, math.nan
        lo, hi = max(lo, times[inside[0]]), min(hi, times[inside[-1]])
    return lo, hi


def closest_approach(
    names: Sequence[str], series, lo: float, hi: float, step: float = GRID_S
) -> Separation:
    """Minimum pairwise distance on a grid over ``[lo, hi]`` (linear interpolation)."""
    if not hi > lo:
        return NONE
    grid = np.arange(lo, hi, step)
    pos = [
        np.stack([np.interp(grid, times, p[:, k]) for k in range(3)], axis=1)
        for times, _, p in series
    ]
    best = NONE
    for i, j in itertools.combinations(range(len(names)), 2):
        d = np.linalg.norm(pos[i] - pos[j], axis=1)
        k = int(np.argmin(d))
        if not best.min_m <= d[k]:
            best = Separation(float(d[k]), (names[i], names[j]), float(grid[k]), 0.0)
    return Separation(best.min_m, best.pair, best.at_s, float(hi - lo))


def separation(tracks: Tracks) -> dict[str, object]:
    """Closest approach in the common mission window and while all are airborne."""
    names = tracks.names
    series = [tracks.series(n) for n in names]
    if any(len(s[0]) < 2 for s in series):
        none = NONE.as_dict()
        return {
            "mission": none,
            "airborne": none,
            "mission_start_skew_s": math.nan,
        }
    mission = closest_approach(names, series, *_window(series, ("mission",)))
    airborne = closest_approach(names, series, *_window(series, AIRBORNE))
    starts = []
    for times, segs, _ in series:
        starts += [times[segs.index("mission")]] if "mission" in segs else []
    t0 = min(starts) if starts else 0.0
    skew = max(starts) - min(starts) if len(starts) == len(names) else math.nan
    return {
        "mission": mission.as_dict(t0),
        "airborne": airborne.as_dict(t0),
        "mission_start_skew_s": skew,
    }


@dataclass(frozen=True)
class SwarmPaths:
    """Planned and flown positions per vehicle, s from the swarm's mission start.

    ``planned[name]`` and ``flown[name]`` are ``(t_s, position_world_m)``;
    ``separation`` is ``(t_s, min_distance_m)`` over the time all vehicles
    are airborne (any two vehicles' closest distance at each instant).
    """

    names: tuple[str, ...]
    planned: dict[str, tuple[np.ndarray, np.ndarray]]
    flown: dict[str, tuple[np.ndarray, np.ndarray]]
    separation: tuple[np.ndarray, np.ndarray]


def swarm_paths(tracks: Tracks, plans: Sequence, step: float = 0.02) -> SwarmPaths:
    """The flight's paths from ``tracks`` and the mission ``plans`` (one each)."""
    names = tracks.names
    series = [tracks.series(n) for n in names]
    starts = [times[segs.index("mission")] if "mission" in segs else math.nan
              for times, segs, _ in series]  # fmt: skip
    t0 = np.nanmin(starts) if not all(math.isnan(s) for s in starts) else 0.0
    planned, flown = {}, {}
    for name, plan, start, (times, _, pos) in zip(
        names, plans, starts, series, strict=True
    ):
        tau = np.linspace(0.0, plan.tf, 200)
        offset = (start if math.isfinite(start) else t0) - t0
        planned[name] = (offset + tau, plan.sample(tau)[0])
        flown[name] = (times - t0, pos)
    if not all(len(s[0]) > 1 for s in series):  # a vehicle never flew
        return SwarmPaths(names, planned, flown, (np.zeros(0), np.zeros(0)))
    lo, hi = _window(series, AIRBORNE)
    grid = np.arange(lo, hi, step) if hi > lo else np.zeros(0)
    dmin = np.full(len(grid), np.inf)
    at = [np.stack([np.interp(grid, t, p[:, k]) for k in range(3)], axis=1)
          for t, _, p in series]  # fmt: skip
    for i, j in itertools.combinations(range(len(names)), 2):
        dmin = np.minimum(dmin, np.linalg.norm(at[i] - at[j], axis=1))
    return SwarmPaths(names, planned, flown, (grid - t0, dmin))
