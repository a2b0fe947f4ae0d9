"""What the writer learns of a flight for its layout: volume, segments, errors.

`FlightExtent` collects, as the writer sends them, the planned path and
the flown positions (world frame, m),
the mission segment's span (vehicle ns) and the runner's tracking error
per tick (m), and turns them into the
`offboard.recording.layout.blueprint.LayoutFacts` of the default layout.
"""

from __future__ import annotations

import numpy as np

from offboard.recording.layout.blueprint import LayoutFacts
from offboard.recording.paths import FloatArray


def _finite(points: FloatArray) -> FloatArray:
    """The finite rows of ``points`` (n, 3)."""
    points = np.asarray(points, float).reshape(-1, 3)
    return points[np.all(np.isfinite(points), axis=1)]


class FlightExtent:
    """Paths, the mission segment and the errors of one recorded flight."""

    def __init__(self) -> None:
        self.planned: list[FloatArray] = []
        self.flown: list[FloatArray] = []
        self.mission_ns: tuple[int, int] | None = None
        self._error_ns: list[np.ndarray] = []
        self._error_m: list[np.ndarray] = []

    def add_plan(self, strips: list[FloatArray], mission_ns: tuple[int, int] | None):
        """A plan's drawn strips (world m) and its mission segment (vehicle ns)."""
        for strip in strips:
            self.planned.append(_finite(strip))
        if mission_ns is not None and self.mission_ns is None:
            self.mission_ns = (int(mission_ns[0]), int(mission_ns[1]))

    def add_ticks(self, ns: np.ndarray, position: FloatArray, error_m: np.ndarray):
        """A batch of ticks: stamps (n,), estimates (n, 3) m, errors (n,) m."""
        self.flown.append(_finite(position))
        self._error_ns.append(np.asarray(ns, np.int64))
        self._error_m.append(np.asarray(error_m, float))

    def mission_error_max(self) -> float | None:
        """The largest tracking error in the mission segment, m (None: no ticks)."""
        if self.mission_ns is None or not self._error_ns:
            return None
        ns, err = np.concatenate(self._error_ns), np.concatenate(self._error_m)
        inside = (ns >= self.mission_ns[0]) & (ns <= self.mission_ns[1])
        err = err[inside & np.isfinite(err)]
        return float(err.max()) if len(err) else None

    def framed(self) -> FloatArray | None:
        """The points to frame (n, 3), world m: the flown path, else the plan."""
        for parts in (self.flown, self.planned):
            points = np.vstack(parts) if parts else np.zeros((0, 3))
            if len(points):
                return points
        return None

    def facts(self, live: bool) -> LayoutFacts:
        """The layout's facts: framed on the flown path, else the planned one."""
        return LayoutFacts(
            framed=self.framed(),
            mission_ns=self.mission_ns,
            error_max_m=self.mission_error_max(),
            live=live,
        )
