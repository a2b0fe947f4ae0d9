"""The time grid: which node a waypoint or a corridor's window falls on.

Node k is at ``t_k = k dt``, k = 0..N. A waypoint holds at the node nearest
its time (halves up); a corridor at every node of its window, a node on
the window's boundary included.
"""

from __future__ import annotations

import math

import numpy as np

EPS_T = 1e-9
"""Relative tolerance when deciding whether a node lies in a time window."""


def waypoint_node(time: float, dt: float) -> int:
    """The node of a waypoint: ``round(time / dt)``, halves rounded up."""
    return int(math.floor(time / dt + 0.5))


def window_span(start: float, end: float, dt: float, steps: int) -> tuple[int, int]:
    """(first, last) node k with ``start <= k dt <= end``; first > last if none."""
    lo = max(0, math.ceil(start / dt - EPS_T))
    hi = min(steps, math.floor(end / dt + EPS_T))
    return lo, hi


def window_nodes(start: float, end: float, dt: float, steps: int) -> np.ndarray:
    """Nodes k with ``start <= k dt <= end`` (to rounding)."""
    lo, hi = window_span(start, end, dt, steps)
    return np.arange(lo, hi + 1)
