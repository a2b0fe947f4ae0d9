"""Checks every plan gets: losslessness and bounds between the nodes.

The constraints hold at the nodes only. Between nodes the ZOH position is
``r_k + v_k tau + (u_k + g) tau^2 / 2``, exactly quadratic in tau, so its
extreme on an interval is at an end or at the vertex ``tau = -v / a``;
checking those three points per axis gives the exact worst violation.
"""

from __future__ import annotations

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.plan import IntersampleCheck


def lossless_gap(accel: np.ndarray, sigma: np.ndarray) -> float:
    """max_k (sigma_k - ||u_k||), m/s^2; ~0 when the relaxation is lossless."""
    return float(np.max(sigma - np.linalg.norm(accel, axis=1)))


def _box_violation(
    t: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
    a: np.ndarray,
    window: tuple[float, float],
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple[float, float]:
    """Worst violation (m) of a box over ``window`` and when it happens (s).

    0 and the window's start when there is none. Only the intervals that
    can violate are solved exactly: on an interval of length ``h`` the
    quadratic rises at most ``|a| h^2 / 8`` above the higher of its ends,
    so one whose nodes are farther than that inside the box stays inside
    (a window's partial first and last intervals too: they lie in theirs).
    """
    t0 = np.maximum(t[:-1], window[0])
    t1 = np.minimum(t[1:], window[1])
    bulge = np.abs(a) * (np.diff(t) ** 2 / 8)[:, None]  # (intervals, axes), m
    high = np.maximum(position[:-1], position[1:]) + bulge
    low = np.minimum(position[:-1], position[1:]) - bulge
    live = (t1 >= t0) & ((high > upper) | (low < lower)).any(axis=1)
    if not live.any():
        return 0.0, window[0]
    r, v, acc = position[:-1][live], velocity[:-1][live], a[live]
    tk = t[:-1][live]
    lo, hi = (t0[live] - tk)[:, None], (t1[live] - tk)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(acc != 0, -v / acc, lo)
    taus = np.stack([lo.repeat(3, 1), hi.repeat(3, 1), np.clip(vertex, lo, hi)])
    pos = r + v * taus + 0.5 * acc * taus**2  # (3 candidates, intervals, axes)
    excess = np.maximum(pos - upper, lower - pos)
    excess = np.where(np.isfinite(excess), excess, -np.inf)
    flat = int(np.argmax(excess))
    c, i, axis = np.unravel_index(flat, excess.shape)
    if not excess[c, i, axis] > 0:
        return 0.0, window[0]
    return float(excess[c, i, axis]), float(tk[i] + taus[c, i, axis])


def intersample_check(
    m: Mission, t: np.ndarray, position: np.ndarray, velocity: np.ndarray,
    accel: np.ndarray,
) -> IntersampleCheck:  # fmt: skip
    """Worst continuous-time violation of the room and corridor bounds.

    Identical corridors (same window and bounds) are measured once, the
    copies given the first one's violation (`offboard.planning.duplicates`):
    2000 copies cost what one does.
    """
    a = accel + m.gravity
    boxes = [("room", (0.0, m.tf), m.room_lower, m.room_upper)] + [
        (f"corridor[{j}]", (c.start, c.end), c.lower, c.upper)
        for j, c in enumerate(m.corridors)
    ]
    worst, by_block = (0.0, "", 0.0), {}
    measured: dict[tuple[float, float, bytes, bytes], tuple[float, float]] = {}
    for name, window, lower, upper in boxes:
        key = (*window, lower.tobytes(), upper.tobytes())
        if key not in measured:
            measured[key] = _box_violation(
                t, position, velocity, a, window, lower, upper
            )
        amount, when = measured[key]
        by_block[name] = amount
        if amount > worst[0]:
            worst = (amount, name, when)
    return IntersampleCheck(*worst, by_block=by_block)
