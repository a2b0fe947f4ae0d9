"""What the plots get when a recording closes: segment lines and legend corners.

`PlotSamples` keeps, for each time-series view of the default layout
(`offboard.recording.layout.blueprint.PLOT_TABS`), the range of the values sent
to it, a thinned copy of them and how many series it shows. From these,
when the recorder closes:

- `boundary_columns`: a dotted vertical line at every segment's start on
  each plot (``<plot>/segment_starts``, grey `SeriesPoints`), spanning the
  plot's range, so the boundaries line up with the data (the segments lane
  above a tab has its own, slightly different, time axis);
- `PlotSamples.legend_corners`: for each tab, the plot and corner where
  the legend covers the fewest samples (legends cover data otherwise).

Times in vehicle ns on the ``time`` timeline; values in the plot's units.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import rerun as rr

from offboard.recording.paths import GREY

BOUNDARY_ENTITY = "segment_starts"
"""The child entity of a plot that holds its segment lines."""
BOUNDARY_POINTS = 25
"""Dots per segment line."""
BOUNDARY_MARKER = 1.25
"""A dot's size, ui points."""
CORNERS = ("LeftTop", "RightTop", "LeftBottom", "RightBottom")
"""Legend corners, in the order of preference among equals."""
LEGEND_WIDTH = 0.24
"""A legend's width as a share of a plot's (about 140 of 580 points)."""
ENTRY_PX, LEGEND_PAD_PX = 21.0, 14.0
"""A legend line's height and the legend's padding, points."""
PLOTS_PX = 680.0
"""The height the plots of a tab share, points (a 900-point window)."""
PLOT_CHROME_PX = 40.0
"""A plot's title bar and time axis, points."""
KEEP_EVERY = 4
"""Every this many samples of a batch is kept for the legend's placement."""


def _prefix_of(entity: str, origins: Sequence[str]) -> str | None:
    """The longest origin at or above ``entity``, or None."""
    best = None
    for origin in origins:
        if (entity == origin or entity.startswith(origin + "/")) and (
            best is None or len(origin) > len(best)
        ):
            best = origin
    return best


class PlotSamples:
    """Ranges, thinned samples and series counts of the layout's plots."""

    def __init__(self, origins: Sequence[str]):
        """Args: origins: the time-series views' origins."""
        self.origins = tuple(origins)
        self._ns: dict[str, list[np.ndarray]] = {o: [] for o in self.origins}
        self._values: dict[str, list[np.ndarray]] = {o: [] for o in self.origins}
        self._series: dict[str, set[tuple[str, int]]] = {o: set() for o in self.origins}
        self._range: dict[str, tuple[float, float]] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None

    def add(self, entity: str, ns: np.ndarray, values: np.ndarray) -> None:
        """Scalars sent to ``entity``: stamps (n,), values (n,) or (n, k)."""
        ns = np.asarray(ns, np.int64)
        if not len(ns):
            return
        first, last = int(ns.min()), int(ns.max())
        self.first_ns = first if self.first_ns is None else min(self.first_ns, first)
        self.last_ns = last if self.last_ns is None else max(self.last_ns, last)
        origin = _prefix_of(entity, self.origins)
        if origin is None:
            return
        values = np.asarray(values, float).reshape(len(ns), -1)
        finite = values[np.isfinite(values)]
        if len(finite):
            lo, hi = float(finite.min()), float(finite.max())
            old = self._range.get(origin, (lo, hi))
            self._range[origin] = (min(lo, old[0]), max(hi, old[1]))
        for k in range(values.shape[1]):
            self._series[origin].add((entity, k))
        keep = slice(None, None, KEEP_EVERY)
        self._ns[origin].append(np.repeat(ns[keep], values.shape[1]))
        self._values[origin].append(values[keep].reshape(-1))

    def samples(self, origin: str) -> tuple[np.ndarray, np.ndarray]:
        """The kept (ns, value) samples of a plot, finite values only."""
        if not self._ns[origin]:
            return np.zeros(0, np.int64), np.zeros(0)
        ns, v = np.concatenate(self._ns[origin]), np.concatenate(self._values[origin])
        finite = np.isfinite(v)
        return ns[finite], v[finite]

    def value_range(self, origin: str) -> tuple[float, float] | None:
        """The smallest and largest (finite) value sent to a plot, or None."""
        return self._range.get(origin)

    def legend_corners(
        self,
        tabs: Sequence[tuple[Sequence[str], bool]],
        fixed: Mapping[str, tuple[float, float]],
        heights: Mapping[str, float],
    ) -> dict[str, str]:
        """Where each legend goes: plot origin -> corner.

        Args:
            tabs: per tab, its plots' origins and whether they share one
                legend (the same series on each: shown on one plot only).
            fixed: plots with a fixed value range (origin -> (lo, hi)).
            heights: each plot's share of its tab's plot height (0..1).

        Returns:
            For a shared tab, its one plot and corner covering the fewest
            samples; else a corner for every plot.
        """
        chosen: dict[str, str] = {}
        for origins, shared in tabs:
            options = [
                (self._covered(o, c, heights.get(o, 0.33), fixed.get(o)), i, j, o, c)
                for i, o in enumerate(origins)
                for j, c in enumerate(CORNERS)
            ]
            if shared:
                _, _, _, origin, corner = min(options)
                chosen[origin] = corner
            else:
                for origin in origins:
                    mine = [x for x in options if x[3] == origin]
                    chosen[origin] = min(mine)[4]
        return chosen

    def _covered(
        self,
        origin: str,
        corner: str,
        height_share: float,
        fixed: tuple[float, float] | None,
    ) -> int:
        """Samples of a plot under its legend in ``corner``."""
        ns, v = self.samples(origin)
        span = self.value_range(origin) if fixed is None else fixed
        if not len(ns) or span is None or self.first_ns is None:
            return 0
        t0, t1 = float(self.first_ns), float(max(self.last_ns, self.first_ns + 1))
        lo, hi = span
        if hi <= lo:
            hi = lo + 1.0
        x = (ns - t0) / (t1 - t0)
        y = (v - lo) / (hi - lo)
        plot_px = max(PLOTS_PX * height_share - PLOT_CHROME_PX, 1.0)
        entries = len(self._series[origin]) + 1  # and the segment lines
        height = min(1.0, (entries * ENTRY_PX + LEGEND_PAD_PX) / plot_px)
        in_x = x <= LEGEND_WIDTH if corner.startswith("Left") else x >= 1 - LEGEND_WIDTH
        in_y = y >= 1 - height if corner.endswith("Top") else y <= height
        return int(np.count_nonzero(in_x & in_y & (y >= 0) & (y <= 1)))


def boundary_columns(
    starts_ns: Sequence[int], value_range: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """The dots of the segment lines of one plot.

    Args:
        starts_ns: the segments' start stamps, vehicle ns.
        value_range: the plot's (lo, hi), its units.

    Returns:
        (stamps, values), each (len(starts_ns) * BOUNDARY_POINTS,): for
        each start, BOUNDARY_POINTS values evenly from lo to hi.
    """
    lo, hi = value_range
    column = np.linspace(lo, hi, BOUNDARY_POINTS)
    ns = np.repeat(np.asarray(starts_ns, np.int64), BOUNDARY_POINTS)
    return ns, np.tile(column, len(starts_ns))


def log_segment_lines(
    rec: rr.RecordingStream,
    samples: PlotSamples,
    starts_ns: Sequence[int],
    fixed: Mapping[str, tuple[float, float]],
    index: Callable[[np.ndarray], list],
) -> None:
    """Log every plot's segment lines (`boundary_columns`) under the plot.

    Args:
        rec: the recording.
        samples: what was sent to the plots (their ranges).
        starts_ns: the stamps to mark, vehicle ns.
        fixed: plots with a fixed range (origin -> (lo, hi)): lines span it.
        index: the index columns of vehicle stamps (both timelines).
    """
    if not len(starts_ns):
        return
    style = rr.SeriesPoints(
        names=["segment starts"], colors=[GREY], marker_sizes=[BOUNDARY_MARKER]
    )
    for origin in samples.origins:
        span = fixed.get(origin) or samples.value_range(origin)
        if span is None:
            continue
        ns, values = boundary_columns(starts_ns, span)
        entity = f"{origin}/{BOUNDARY_ENTITY}"
        rec.log(entity, style, static=True)
        rec.send_columns(
            entity, indexes=index(ns), columns=rr.Scalars.columns(scalars=values)
        )
