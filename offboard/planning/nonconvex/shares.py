"""Each vehicle's share of the linearised keep-outs of one decomposed SCP iteration.

About the reference trajectories (the last accepted iterate), the joint
linearisation of a vehicle pair is, per interval near the pair and on both
of its nodes (the normal ``n`` of `keepout.pair_rows`),

    n . (r_i - r_j) >= D + b_i + b_j,    D = d_min + margin,

with ``b = |u + g| dt^2 / 8`` each vehicle's own ZOH bulge on that
interval (a variable of its subproblem, `vehicle_program.Rows`; ``b_i +
b_j`` is at least the relative bulge, so the whole continuous path keeps
``D``). The decomposition splits it into two rows that add up to it:
with the reference's gap ``gap = D + b_i,ref + b_j,ref - n . (r_i,ref -
r_j,ref)``, vehicle i takes

    n . r_i - b_i >= n . r_i,ref - b_i,ref + gap / 2

and vehicle j the mirror row ``-n . r_j - b_j >= -n . r_j,ref - b_j,ref +
gap / 2``. Each vehicle then solves its own SOCP against fixed rows, and
any two solutions satisfying their rows satisfy the joint row: the
vehicles move in parallel and the pair still keeps its linearised
separation. A gap one vehicle cannot close (a wall behind it) is left as
slack, and the next iteration splits what remains again, so it closes
geometrically.

Only pairs within reach get rows: those whose reference chords come within
``D`` plus the two trust regions' reach (``sqrt(3)`` times each per-axis
radius). Obstacles are the vehicle's own (`keepout.obstacle_rows`, their
bulge made the solution's own the same way).
"""

from __future__ import annotations

import math

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.nonconvex.keepout import (
    Halfspaces,
    Trajectory,
    obstacle_rows,
    pair_chord_distances,
    pair_rows,
)
from offboard.planning.nonconvex.vehicle_program import Rows


def concat_rows(parts: list[Rows]) -> Rows:
    """All rows of ``parts``, in order, groups renumbered."""
    parts = [p for p in parts if p.size]
    if not parts:
        return Rows.empty()
    starts = np.cumsum([0] + [p.groups for p in parts])
    cat = lambda f: np.concatenate([getattr(p, f) for p in parts])  # noqa: E731
    return Rows(
        cat("node"), cat("interval"), cat("normal"), cat("offset"),
        np.concatenate([p.group + s for p, s in zip(parts, starts, strict=False)]),
    )  # fmt: skip


def with_intervals(h: Halfspaces, steps: int) -> tuple[Halfspaces, np.ndarray]:
    """The interval of every row of one `keepout.obstacle_rows`/`pair_rows` call.

    Such a call lists the active intervals' start nodes, then their end
    nodes, each in interval order with the fixed nodes 0 and N left out;
    the groups number the intervals in order. So the end-node rows begin
    where the group stops increasing. A lone row on node 1 = N - 1 (N = 2)
    belongs to either interval: it is returned twice, once for each.
    """
    k = h.size
    if k == 0:
        return h, np.zeros(0, int)
    drop = np.flatnonzero(h.group[1:] <= h.group[:-1])
    if len(drop):
        end = np.arange(k) > drop[0]
    elif h.node[0] == 1 and steps > 2:
        end = np.ones(k, bool)
    elif h.node[0] == steps - 1 and steps > 2:
        end = np.zeros(k, bool)
    else:  # N = 2: node 1 ends interval 0 and starts interval 1
        twice = Halfspaces(*(np.concatenate([x, x]) for x in
                             (h.vehicle, h.other, h.node, h.normal, h.offset)),
                           np.concatenate([h.group, h.group]))  # fmt: skip
        return twice, np.array([0, 1])
    return h, h.node - end.astype(int)


def _bulge(du: np.ndarray, dt: float) -> np.ndarray:
    """|du| dt^2 / 8 per row: how far a ZOH parabola leaves its chord, m."""
    return np.linalg.norm(du, axis=1) * dt * dt / 8


def obstacle_share(
    m: Mission, vehicle: int, ref: Trajectory, margin: float, reach: float
) -> Rows:
    """The vehicle's obstacle rows (`keepout.obstacle_rows`), bulge made exact."""
    parts = []
    g, dt = m.gravity, m.dt
    for obstacle in m.obstacles:
        h = obstacle_rows(vehicle, ref, (obstacle,), g, dt, margin, reach,
                          (m.room_lower, m.room_upper))  # fmt: skip
        h, k = with_intervals(h, m.steps)
        if not h.size:
            continue
        offset = h.offset - _bulge(ref.accel[k] + g, dt)
        parts.append(Rows(h.node, k, h.normal, offset, h.group))
    return concat_rows(parts)


def pair_shares(
    m: Mission,
    ij: tuple[int, int],
    refs: tuple[Trajectory, Trajectory],
    separation: float,
    reach: float,
    tie: np.ndarray,
) -> tuple[Rows, Rows]:
    """Vehicle i's and j's shares of the pair's rows (module docstring)."""
    ri, rj = refs
    h = pair_rows(ij[0], ij[1], ri, rj, False, separation, m.dt, reach, tie)
    h, k = with_intervals(h, m.steps)
    if not h.size:
        return Rows.empty(), Rows.empty()
    mid = np.sum(h.normal * (ri.position[h.node] + rj.position[h.node]), axis=1)
    # each takes half of the reference's gap D + b_i + b_j - n . (r_i - r_j)
    skew = (_bulge(rj.accel[k] + m.gravity, m.dt)
            - _bulge(ri.accel[k] + m.gravity, m.dt)) / 2  # fmt: skip
    half = separation / 2
    return (
        Rows(h.node, k, h.normal, half + mid / 2 + skew, h.group),
        Rows(h.node, k, -h.normal, half - mid / 2 - skew, h.group),
    )


def pairs_within_reach(
    refs: list[Trajectory], dt: float, separation: float, reach: np.ndarray
) -> list[tuple[int, int]]:
    """Pairs (i < j) whose reference chords come within ``separation`` + reach.

    ``reach`` (M,) is how far each vehicle can move in this iteration, m;
    the chord distance has the ZOH bulge taken off (a lower bound).
    """
    m = len(refs)
    if m < 2:
        return []
    i, j = np.triu_indices(m, 1)
    pairs = list(zip(i.tolist(), j.tolist(), strict=True))
    dist = pair_chord_distances(refs, pairs, dt, [r.accel for r in refs])
    near = dist.min(axis=1) <= separation + reach[i] + reach[j]
    return [p for p, keep in zip(pairs, near, strict=True) if keep]


def shared_rows(
    missions: tuple[Mission, ...],
    refs: list[Trajectory],
    radii: np.ndarray,
    separation: float,
    margins: tuple[float, float],
) -> tuple[list[Rows], int]:
    """Each vehicle's rows (obstacles and its pair shares), and the pairs with rows.

    Args:
        missions: the vehicles (one time grid).
        refs: the reference trajectories.
        radii: per-vehicle trust radius per axis, m.
        separation: required distance, m (0: none).
        margins: (obstacle, separation) margins, m.
    """
    reach = np.asarray(radii) * math.sqrt(3)
    parts: list[list[Rows]] = [
        [obstacle_share(m, i, refs[i], margins[0], float(reach[i]))]
        for i, m in enumerate(missions)
    ]
    if not separation:
        return [concat_rows(p) for p in parts], 0
    d = separation + margins[1]
    pairs = pairs_within_reach(refs, missions[0].dt, d, reach)
    for i, j in pairs:
        tie = missions[i].start_position - missions[j].start_position
        a, b = pair_shares(missions[i], (i, j), (refs[i], refs[j]), d,
                           float(reach[i] + reach[j]), tie)  # fmt: skip
        parts[i].append(a)
        parts[j].append(b)
    return [concat_rows(p) for p in parts], len(pairs)
