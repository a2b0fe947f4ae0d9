"""How close the vehicles of a swarm came to each other in flight.

Every runner reports, each setpoint tick, its vehicle time, the segment it
flies and the estimated position (the motion-capture estimate the vehicle
streams, fused by the runner's filter); the swarm runner stamps it with the
wall clock (`Tracks`; ``time.monotonic`` is one clock for every process
of the machine). Vehicles may run on different clocks (separate
emulators, real vehicles), so each vehicle's vehicle time is mapped onto
the shared wall clock by a least-squares line ``wall = a + b t`` (the
wall stamps jitter with thread scheduling; the vehicle time of the
estimate does not), and all positions are interpolated onto one grid.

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
"""Spacing of the common time grid, wall s."""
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

    def add(self, name: str, t: float, segment: str, position_world) -> None:
        """One tick of ``name`` (the `offboard.swarm_member.TickCallback`)."""
        row = (time.monotonic(), float(t), segment, np.array(position_world, float))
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

    def series(self, name: str) -> tuple[np.ndarray, list[str], np.ndarray]:
        """``name``'s samples: times on the common clock (s), segments, positions."""
        with self._lock:
            rows = list(self._rows[name])
        if len(rows) < 2:
            return np.zeros(0), [], np.zeros((0, 3))
        wall = np.array([r[0] for r in rows])
        t = np.array([r[1] for r in rows])
        b, a = np.polyfit(t, wall, 1)
        return a + b * t, [r[2] for r in rows], np.stack([r[3] for r in rows])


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
            "mission_start_skew_wall_s": math.nan,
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
        "mission_start_skew_wall_s": skew,
    }
