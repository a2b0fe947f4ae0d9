"""Keep-out constraints linearised into half-spaces, and their exact checks.

Obstacles and other vehicles make the feasible set non-convex. About a
reference trajectory (the last SCP iterate), every interval
``[t_k, t_k+1]`` that comes near a keep-out gets one half-space, imposed
on both of its nodes, so the whole chord between them satisfies it:

- obstacle: ``n . r >= h(n) + margin + c_k`` with ``h`` the obstacle's
  support function. Any unit ``n`` makes this a conservative (inner)
  constraint; ``n`` is the outward normal at the point of the reference
  chord nearest to the obstacle, so a reference that already clears the
  obstacle satisfies its own new half-space (iterates stay feasible and
  the fuel decreases monotonically once one is). A chord that cuts into
  the obstacle gets the direction perpendicular to the chord that needs
  the least push to clear the obstacle; ties go to the right of the
  direction of travel (the deterministic nudge for symmetric cases).
- vehicle pair (i, j): ``n . (r_i - r_j) >= d_min + margin + c_k`` with
  ``n`` the unit vector from the origin to the nearest point of the
  relative chord (``||x|| >= n . x`` makes it conservative); a relative
  chord through the origin (the vehicles meet) gets the right-hand
  perpendicular of the relative motion.

``c_k = |a_k| dt^2 / 8`` with the reference's acceleration ``a = u + g``
(``|a_i - a_j| dt^2 / 8`` for a pair) is how far the ZOH parabola bulges
from its chord, so the continuous-time path keeps the margin too.
Intervals farther from a keep-out than it can be reached within the trust
region are skipped (they cannot become active in this iteration).

The checks are in continuous time: the pairwise distance is minimised
exactly on each interval (the relative position is quadratic in time, its
squared norm quartic: the roots of the cubic derivative are the only
interior candidates); the obstacle clearance is sampled at
``CLEARANCE_SAMPLES`` points per interval, and because a signed distance
is 1-Lipschitz the true minimum is within ``max speed * dt /
(2 CLEARANCE_SAMPLES)`` of the sampled one (reported with the check).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from offboard.mission.obstacles import Obstacle

CLEARANCE_SAMPLES = 32
"""Samples per interval of the continuous-time obstacle clearance check."""

_GOLDEN = (math.sqrt(5) - 1) / 2


@dataclass(frozen=True)
class Trajectory:
    """A ZOH trajectory on the shared grid (world frame, SI).

    Attributes:
        position: (N+1, 3), m.
        velocity: (N+1, 3), m/s.
        accel: commanded u (N, 3), m/s^2; the vehicle accelerates u + g.
    """

    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True)
class Halfspaces:
    """Rows ``normal . (r[vehicle, node] - r[other, node]) >= offset``.

    ``other`` is -1 for an obstacle row or a row against a fixed vehicle
    (whose position is folded into ``offset``). ``vehicle`` and ``other``
    index the vehicles being planned. ``group`` numbers the keep-out
    intervals 0..G-1: the (up to two) rows of one interval share a group,
    and so one slack in the SCP subproblem.
    """

    vehicle: np.ndarray
    other: np.ndarray
    node: np.ndarray
    normal: np.ndarray
    offset: np.ndarray
    group: np.ndarray

    @staticmethod
    def empty() -> Halfspaces:
        """No rows."""
        i = np.zeros(0, int)
        return Halfspaces(i, i, i, np.zeros((0, 3)), np.zeros(0), i)

    @property
    def groups(self) -> int:
        """Number of groups (intervals with rows)."""
        return int(self.group.max()) + 1 if self.size else 0

    @staticmethod
    def concat(parts: list[Halfspaces]) -> Halfspaces:
        """All rows of ``parts``, in order, groups renumbered."""
        if not parts:
            return Halfspaces.empty()
        starts = np.cumsum([0] + [p.groups for p in parts])
        return Halfspaces(
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in ("vehicle", "other", "node", "normal", "offset")
            ),
            np.concatenate([p.group + s for p, s in zip(parts, starts, strict=False)]),
        )

    @property
    def size(self) -> int:
        """Number of rows."""
        return len(self.offset)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(norm > 1e-12, norm, 1.0)


def right_of(direction: np.ndarray) -> np.ndarray:
    """Unit horizontal right-hand perpendicular of each row (+x if vertical)."""
    d = np.atleast_2d(direction)
    right = np.stack([d[:, 1], -d[:, 0], np.zeros(len(d))], axis=1)
    small = np.linalg.norm(right, axis=1) < 1e-9
    right[small] = [1.0, 0.0, 0.0]
    return _unit(right)


def _nearest_on_chords(obstacle: Obstacle, a: np.ndarray, b: np.ndarray):
    """Point of each chord a->b nearest to (or deepest in) the obstacle.

    The signed distance is convex, so it is unimodal along a chord and a
    golden-section search finds its minimum (to ~1e-7 of the chord).
    Returns (points (K, 3), signed distances (K,)).
    """
    lo, hi = np.zeros(len(a)), np.ones(len(a))

    def f(s: np.ndarray) -> np.ndarray:
        return obstacle.signed_distance(a + s[:, None] * (b - a))

    x1, x2 = hi - _GOLDEN * (hi - lo), lo + _GOLDEN * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(34):
        left = f1 <= f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        x2n = np.where(left, x1, lo + _GOLDEN * (hi - lo))
        x1n = np.where(left, hi - _GOLDEN * (hi - lo), x2)
        x1, x2 = x1n, x2n
        f1, f2 = f(x1), f(x2)
    s = (lo + hi) / 2
    candidates = np.stack([np.zeros_like(s), s, np.ones_like(s)])
    values = np.stack([f(c) for c in candidates])
    best = np.argmin(values, axis=0)
    s = candidates[best, np.arange(len(s))]
    points = a + s[:, None] * (b - a)
    return points, obstacle.signed_distance(points)


def room_support(normals: np.ndarray, room: tuple[np.ndarray, np.ndarray]):
    """``max over the room of n . x`` per row (inf where the room is open)."""
    lo, hi = room
    with np.errstate(invalid="ignore"):
        terms = np.maximum(normals * lo, normals * hi)
    terms = np.where(normals == 0, 0.0, terms)
    return np.sum(terms, axis=-1)


def _least_push(
    obstacle: Obstacle, point: np.ndarray, along: np.ndarray, room, need: np.ndarray
):
    """Unit directions perpendicular to ``along`` that clear ``point`` soonest.

    16 directions in the plane perpendicular to each chord, starting at the
    right-hand side of travel; the one with the smallest ``h(n) - n . p``
    wins (the first on ties), so symmetric cases resolve to the right.
    Directions whose cleared side (``need`` m beyond the obstacle) lies
    outside the room are not taken.
    """
    e = _unit(along)
    right = right_of(e)
    up = np.cross(right, e)
    angles = 2 * math.pi * np.arange(16) / 16
    dirs = (
        np.cos(angles)[:, None, None] * right[None] + np.sin(angles)[:, None, None] * up
    )  # (16, K, 3)
    push = np.stack([obstacle.support(d) - np.sum(d * point, axis=1) for d in dirs])
    blocked = np.stack(
        [room_support(d, room) - obstacle.support(d) <= need for d in dirs]
    )
    push = np.where(blocked, np.inf, push) + 1e-9 * np.arange(16)[:, None]
    best = np.argmin(push, axis=0)
    return dirs[best, np.arange(len(point))]


def _bulge(accel_world: np.ndarray, dt: float) -> np.ndarray:
    """How far a ZOH parabola leaves its chord, |a| dt^2 / 8 per interval, m."""
    return np.linalg.norm(accel_world, axis=1) * dt * dt / 8


def _interior_rows(nodes_k: np.ndarray, steps: int):
    """Both ends of each interval, without the fixed nodes 0 and N."""
    node = np.concatenate([nodes_k, nodes_k + 1])
    which = np.concatenate([np.arange(len(nodes_k))] * 2)
    keep = (node > 0) & (node < steps)
    return node[keep], which[keep]


def obstacle_rows(
    vehicle: int,
    ref: Trajectory,
    obstacles: tuple[Obstacle, ...],
    gravity: np.ndarray,
    dt: float,
    margin: float,
    reach: float,
    room: tuple[np.ndarray, np.ndarray],
) -> Halfspaces:
    """Half-spaces keeping vehicle ``vehicle`` off every obstacle (see module).

    ``room`` is (lower, upper), m: a cut-in chord is never pushed out of it.
    """
    steps = len(ref.accel)
    a, b = ref.position[:-1], ref.position[1:]
    bulge = _bulge(ref.accel + gravity, dt)
    parts = []
    for obstacle in obstacles:
        point, dist = _nearest_on_chords(obstacle, a, b)
        active = np.flatnonzero(dist <= margin + bulge + reach)
        if not len(active):
            continue
        normal = obstacle.normal(point[active])
        room_side = room_support(normal, room) - obstacle.support(normal)
        cut = (dist[active] <= 1e-9) | (room_side <= margin + bulge[active])
        if np.any(cut):
            normal[cut] = _least_push(
                obstacle,
                point[active][cut],
                (b - a)[active][cut],
                room,
                (margin + bulge[active])[cut],
            )
        offset = obstacle.support(normal) + margin + bulge[active]
        node, which = _interior_rows(active, steps)
        parts.append(
            Halfspaces(
                np.full(len(node), vehicle), np.full(len(node), -1), node,
                normal[which], offset[which], which,
            )
        )  # fmt: skip
    return Halfspaces.concat(parts)


def pair_rows(
    i: int,
    j: int,
    ref_i: Trajectory,
    ref_j: Trajectory,
    j_fixed: bool,
    separation: float,
    dt: float,
    reach: float,
    tie_direction: np.ndarray,
) -> Halfspaces:
    """Half-spaces keeping vehicles i and j ``separation`` apart (see module).

    ``separation`` includes the margin. With ``j_fixed``, j's positions
    are constants folded into the offsets (prioritised planning).
    ``tie_direction`` is used where the vehicles coincide and do not move
    relative to each other (normally the horizontal offset of their starts).
    """
    steps = len(ref_i.accel)
    d = ref_i.position - ref_j.position
    da, db = d[:-1], d[1:]
    e = db - da
    ee = np.sum(e * e, axis=1)
    s = np.clip(-np.sum(da * e, axis=1) / np.where(ee > 1e-18, ee, 1.0), 0.0, 1.0)
    nearest = da + s[:, None] * e
    dist = np.linalg.norm(nearest, axis=1)
    bulge = _bulge(ref_i.accel - ref_j.accel, dt)
    active = np.flatnonzero(dist <= separation + bulge + reach)
    if not len(active):
        return Halfspaces.empty()
    normal = _unit(nearest[active])
    meet = dist[active] <= 1e-6
    if np.any(meet):
        still = ee[active][meet] <= 1e-12
        lateral = right_of(e[active][meet])
        lateral[still] = _unit(tie_direction)
        normal[meet] = lateral
    offset = separation + bulge[active]
    node, which = _interior_rows(active, steps)
    normal, offset = normal[which], offset[which]
    if j_fixed:
        offset = offset + np.sum(normal * ref_j.position[node], axis=1)
    return Halfspaces(
        np.full(len(node), i), np.full(len(node), -1 if j_fixed else j), node,
        normal, offset, which,
    )  # fmt: skip


def _zoh_samples(traj: Trajectory, gravity: np.ndarray, dt: float, samples: int):
    """Positions at ``samples`` points per interval plus the last node, (K, 3)."""
    tau = (np.arange(samples) / samples * dt)[None, :, None]
    a = (traj.accel + gravity)[:, None, :]
    pos = (
        traj.position[:-1, None, :]
        + traj.velocity[:-1, None, :] * tau
        + 0.5 * a * tau**2
    )
    return np.concatenate([pos.reshape(-1, 3), traj.position[-1:]])


@dataclass(frozen=True)
class ClearanceCheck:
    """Worst obstacle clearance in continuous time (sampled, see module).

    Attributes:
        clearance_m: smallest signed distance to any obstacle, m (inf
            without obstacles; negative means inside).
        obstacle: index of that obstacle (-1 without obstacles).
        time_s: when, s.
        resolution_m: the true minimum is at least ``clearance_m -
            resolution_m`` (max speed * dt / (2 samples)).
        by_obstacle: smallest clearance of each obstacle, m.
    """

    clearance_m: float
    obstacle: int
    time_s: float
    resolution_m: float
    by_obstacle: tuple[float, ...]


def clearance(
    traj: Trajectory, obstacles: tuple[Obstacle, ...], gravity: np.ndarray, dt: float
) -> ClearanceCheck:
    """Worst clearance of ``traj`` from ``obstacles`` between and at nodes."""
    samples = CLEARANCE_SAMPLES
    speed = float(np.max(np.linalg.norm(traj.velocity, axis=1))) + float(
        np.max(np.linalg.norm(traj.accel + gravity, axis=1)) * dt
    )
    resolution = speed * dt / (2 * samples)
    if not obstacles:
        return ClearanceCheck(math.inf, -1, 0.0, resolution, ())
    pos = _zoh_samples(traj, gravity, dt, samples)
    times = np.arange(len(pos)) * dt / samples
    dists = np.stack([o.signed_distance(pos) for o in obstacles])
    j, k = np.unravel_index(int(np.argmin(dists)), dists.shape)
    return ClearanceCheck(
        float(dists[j, k]), int(j), float(times[k]), resolution,
        tuple(float(x) for x in dists.min(axis=1)),
    )  # fmt: skip


def _real_cubic_roots(c3, c2, c1, c0) -> np.ndarray:
    """Real roots of c3 x^3 + c2 x^2 + c1 x + c0 per row, NaN-padded (K, 3)."""
    out = np.full((len(c0), 3), np.nan)
    scale = np.maximum.reduce(
        [abs(c3), abs(c2), abs(c1), abs(c0), np.full_like(c0, 1e-300)]
    )
    cubic = abs(c3) > 1e-9 * scale
    if np.any(cubic):
        m = np.zeros((int(cubic.sum()), 3, 3))
        m[:, 0, :] = -np.stack([c2[cubic], c1[cubic], c0[cubic]], 1) / c3[cubic, None]
        m[:, 1, 0] = m[:, 2, 1] = 1.0
        roots = np.linalg.eigvals(m)
        out[cubic] = np.where(abs(roots.imag) < 1e-7, roots.real, np.nan)
    quad = ~cubic & (abs(c2) > 1e-9 * scale)
    if np.any(quad):
        disc = c1[quad] ** 2 - 4 * c2[quad] * c0[quad]
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        out[quad, 0] = (-c1[quad] + sq) / (2 * c2[quad])
        out[quad, 1] = (-c1[quad] - sq) / (2 * c2[quad])
    lin = ~cubic & ~quad & (abs(c1) > 1e-12 * scale)
    out[lin, 0] = -c0[lin] / c1[lin]
    return out


def interval_distances(
    d: np.ndarray, w: np.ndarray, q: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact minimum of ``|d + w tau + q tau^2 / 2|`` on ``[0, dt]`` per row.

    Args:
        d: relative positions at the interval starts (K, 3), m.
        w: relative velocities there (K, 3), m/s.
        q: relative accelerations, constant on each interval (K, 3), m/s^2.
        dt: interval length, s.

    Returns:
        The minimum distance of each interval (K,), m, and when (K,), s
        from the interval start. The squared norm is quartic in ``tau``;
        its minimum is at an end or a real root of the cubic derivative.
    """
    dot = lambda x, y: np.sum(x * y, axis=1)  # noqa: E731
    roots = _real_cubic_roots(
        0.5 * dot(q, q), 1.5 * dot(w, q), dot(w, w) + dot(d, q), dot(d, w)
    )
    taus = np.column_stack([np.zeros(len(d)), np.full(len(d), dt), roots])
    taus = np.where((taus >= 0) & (taus <= dt), taus, 0.0)
    rel = (
        d[:, None]
        + w[:, None] * taus[..., None]
        + 0.5 * q[:, None] * taus[..., None] ** 2
    )
    dist = np.linalg.norm(rel, axis=2)
    best = np.argmin(dist, axis=1)
    k = np.arange(len(d))
    return dist[k, best], taus[k, best]


def pair_distance(a: Trajectory, b: Trajectory, dt: float) -> tuple[float, float]:
    """Exact minimum distance between two ZOH trajectories, (m, time s).

    The relative position ``d + w tau + q tau^2 / 2`` (gravity cancels) is
    minimised on every interval by `interval_distances`.
    """
    dist, tau = interval_distances(
        a.position[:-1] - b.position[:-1],
        a.velocity[:-1] - b.velocity[:-1],
        a.accel - b.accel,
        dt,
    )
    k = int(np.argmin(dist))
    return float(dist[k]), float(k * dt + tau[k])


def chord_clearances(
    traj: Trajectory,
    obstacles: tuple[Obstacle, ...],
    gravity: np.ndarray,
    dt: float,
    bulge_accel: np.ndarray,
) -> np.ndarray:
    """Per interval, the chord's obstacle clearance minus the ZOH bulge (N,), m.

    The bulge is that of ``bulge_accel`` (u, (N, 3), m/s^2): with the
    trajectory's own u a lower bound on the continuous-time clearance (a
    signed distance is 1-Lipschitz and the parabola stays within the bulge
    of its chord); with the reference's u exactly what the half-spaces of
    `obstacle_rows` hold the trajectory to.
    """
    a, b = traj.position[:-1], traj.position[1:]
    bulge = _bulge(bulge_accel + gravity, dt)
    out = np.full(len(a), math.inf)
    for obstacle in obstacles:
        out = np.minimum(out, _nearest_on_chords(obstacle, a, b)[1] - bulge)
    return out


def pair_chord_distances(
    trajs: list[Trajectory],
    pairs: list[tuple[int, int]],
    dt: float,
    bulge_accels: list[np.ndarray],
) -> np.ndarray:
    """Per pair and interval, relative chord distance minus the bulge (P, N), m.

    The bulge is that of ``bulge_accels`` (one u (N, 3) per trajectory,
    m/s^2): the trajectories' own u give a lower bound on the
    continuous-time distance, the reference's u exactly what the
    half-spaces of `pair_rows` hold them to.
    """
    if not pairs:
        return np.zeros((0, len(trajs[0].accel)))
    i, j = (np.array(x) for x in zip(*pairs, strict=True))
    pos = np.stack([t.position for t in trajs])
    acc = np.stack(bulge_accels)
    d = pos[i] - pos[j]
    da, e = d[:, :-1], np.diff(d, axis=1)
    ee = np.sum(e * e, axis=2)
    s = np.clip(-np.sum(da * e, axis=2) / np.where(ee > 1e-18, ee, 1.0), 0.0, 1.0)
    dist = np.linalg.norm(da + s[..., None] * e, axis=2)
    return dist - np.linalg.norm(acc[i] - acc[j], axis=2) * dt * dt / 8


def min_separation(
    trajs: list[Trajectory], dt: float
) -> tuple[float, tuple[int, int], float]:
    """Worst pairwise distance in continuous time: (m, (i, j), time s)."""
    worst = (math.inf, (-1, -1), 0.0)
    for i, j in itertools.combinations(range(len(trajs)), 2):
        dist, when = pair_distance(trajs[i], trajs[j], dt)
        if dist < worst[0]:
            worst = (dist, (i, j), when)
    return worst
