"""Initial guess of the decomposed swarm SCP: free plans kept right round conflicts.

Each vehicle's plan without the others (its free plan) is the start. Two
free plans *conflict* where they come closer than the separation at the
same time; the midpoint of the two vehicles at their closest approach is
the conflict's point and the time its time. A symmetric crossing swap
makes every conflict point the same (the centre), and any straight nudge
then makes them meet somewhere else.

So every vehicle with conflicts is given one rotation sense: it passes
its conflict centre (the mean of its conflict points) keeping the centre
on its left, i.e. counter-clockwise seen from above, like traffic on a
roundabout, at least the radius of a roundabout on which its ``k + 1``
conflicting vehicles fit ``separation`` apart with 15 % to spare,
``1.15 (k + 1) separation / (2 pi)``. The lateral offset (right of its
travel) that achieves it rises from 0 at the start to its full value at
the conflict time and back to 0 at the end (a quarter sine each side), so
vehicles that share a centre are spread round it at the time they meet
there. Two vehicles with one conflict each pass each other on the right.
The guess is clipped to the room; it need not be dynamically feasible
(it is only the first linearisation point and trust-region centre).
"""

from __future__ import annotations

import math

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.nonconvex.keepout import Trajectory, right_of

ROUNDABOUT_SPARE = 1.15
"""The roundabout's circumference holds the conflicting vehicles this much
more than ``separation`` apart."""


def _closest_approach(
    free: list[Trajectory], separation: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Conflicting pairs (P, 2), their conflict points (P, 3) and nodes (P,)."""
    m = len(free)
    i, j = np.triu_indices(m, 1)
    pos = np.stack([t.position for t in free])
    gaps = np.linalg.norm(pos[i] - pos[j], axis=2)  # (P, N+1)
    node = np.argmin(gaps, axis=1)
    close = gaps[np.arange(len(i)), node] < separation
    i, j, node = i[close], j[close], node[close]
    points = (pos[i, node] + pos[j, node]) / 2
    return np.stack([i, j], axis=1), points, node


def _profile(steps: int, peak: int) -> np.ndarray:
    """0 at both ends, 1 at node ``peak``, quarter sines in between (N+1,)."""
    k = np.arange(steps + 1, dtype=float)
    peak = min(max(peak, 1), steps - 1)
    up = np.sin(0.5 * math.pi * k / peak)
    down = np.sin(0.5 * math.pi * (steps - k) / (steps - peak))
    return np.where(k <= peak, up, down)


def crossing_guesses(
    missions: tuple[Mission, ...], free: list[Trajectory], separation: float
) -> list[Trajectory]:
    """The free plans kept right round their conflicts (module docstring)."""
    if not separation or len(free) < 2:
        return list(free)
    pairs, points, nodes = _closest_approach(free, separation)
    out = []
    for v, (m, f) in enumerate(zip(missions, free, strict=True)):
        mine = np.flatnonzero((pairs[:, 0] == v) | (pairs[:, 1] == v))
        if not len(mine):
            out.append(f)
            continue
        centre = points[mine].mean(axis=0)
        peak = int(round(float(np.mean(nodes[mine]))))
        travel = f.position[min(peak + 1, m.steps)] - f.position[max(peak - 1, 0)]
        if np.linalg.norm(travel[:2]) < 1e-9:
            travel = m.final_position - m.start_position
        right = right_of(travel)[0]
        radius = ROUNDABOUT_SPARE * (len(mine) + 1) * separation / (2 * math.pi)
        already = float(np.dot(f.position[peak] - centre, right))
        shift = max(0.0, radius - already)
        bump = shift * _profile(m.steps, peak)[:, None] * right
        position = np.clip(f.position + bump, m.room_lower, m.room_upper)
        position[0], position[-1] = f.position[0], f.position[-1]
        out.append(Trajectory(position, f.velocity, f.accel))
    return out
