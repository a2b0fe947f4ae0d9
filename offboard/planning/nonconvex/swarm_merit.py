"""The decomposed SCP's merit, per vehicle, and the swarm's exact separation check.

Merit (what every accepted step decreases): ``fuel + w * violation``, the
violation summed per interval: obstacle margin minus the chord clearance
less the ZOH bulge ``|a| dt^2 / 8`` (as `stack.violation`); separation
plus margin minus the relative chord distance less the two vehicles'
bulges ``(|a_i| + |a_j|) dt^2 / 8`` (at least the relative bulge
``|a_i - a_j| dt^2 / 8`` of `stack.violation`: what the decomposed rows
can hold each vehicle to on its own, `vehicle_program.Rows`). Zero
violation therefore bounds the continuous-time distances. Split per
vehicle: its fuel, its obstacle terms and half of each of its pair terms,
so the vehicles' local merits add up to the swarm's.

Separation check (continuous time, exact): the relative position of two
ZOH trajectories is quadratic on each interval; `keepout.interval_distances`
minimises it exactly (the real roots of the cubic derivative). Doing that
for every pair and interval costs M^2 N eigenvalue problems, so a cheap
lower bound (chord distance minus the bulge) and upper bound (the distance
at the nodes) prune first: only intervals whose lower bound is below both
the required separation and the smallest upper bound can hold the minimum
or a violation, and only those are minimised exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.nonconvex.keepout import (
    Trajectory,
    chord_clearances,
    interval_distances,
    pair_chord_distances,
)
from offboard.planning.nonconvex.vehicle_program import Rows


@dataclass(frozen=True)
class LocalMerit:
    """The merit split per vehicle.

    Attributes:
        fuel: (M,), m/s.
        violation_m: (M,) obstacle terms plus half of the pair terms, m.
        weight: the penalty per metre, (m/s)/m.
    """

    fuel: np.ndarray
    violation_m: np.ndarray
    weight: float

    @property
    def local(self) -> np.ndarray:
        """Each vehicle's merit, m/s."""
        return self.fuel + self.weight * self.violation_m

    @property
    def total(self) -> float:
        """The swarm's merit, m/s."""
        return float(np.sum(self.local))


def own_bulges(m: Mission, t: Trajectory) -> np.ndarray:
    """How far ``t``'s ZOH parabola leaves each chord, ``|u + g| dt^2 / 8`` (N,), m."""
    return np.linalg.norm(t.accel + m.gravity, axis=1) * m.dt**2 / 8


def all_pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (i, j), i < j, of every pair of ``m`` vehicles."""
    return np.triu_indices(m, 1)


def local_merit(
    missions: tuple[Mission, ...],
    trajs: list[Trajectory],
    sigmas: list[np.ndarray],
    separation: float,
    margins: tuple[float, float],
    weight: float,
) -> LocalMerit:
    """Each vehicle's fuel and share of the violation (module docstring)."""
    m0 = missions[0]
    dt = m0.dt
    fuel = np.array([dt * float(np.sum(s)) for s in sigmas])
    viol = np.zeros(len(trajs))
    for k, (m, t) in enumerate(zip(missions, trajs, strict=True)):
        if m.obstacles:
            c = chord_clearances(t, m.obstacles, m0.gravity, dt, t.accel)
            viol[k] += float(np.sum(np.maximum(0.0, margins[0] - c)))
    if separation and len(trajs) > 1:
        i, j = all_pairs(len(trajs))
        pairs = list(zip(i.tolist(), j.tolist(), strict=True))
        zero = [np.zeros_like(t.accel) for t in trajs]
        chord = pair_chord_distances(trajs, pairs, dt, zero)
        bulge = np.stack([own_bulges(m0, t) for t in trajs])
        dist = chord - bulge[i] - bulge[j]
        per_pair = np.sum(np.maximum(0.0, separation + margins[1] - dist), axis=1)
        np.add.at(viol, i, per_pair / 2)
        np.add.at(viol, j, per_pair / 2)
    return LocalMerit(fuel, viol, weight)


@dataclass(frozen=True)
class SeparationCheck:
    """The swarm's smallest pairwise distance in continuous time.

    Attributes:
        distance_m: exact minimum over every pair and time, m (inf for one
            vehicle).
        pair: the two vehicles (-1, -1 for one vehicle).
        time_s: when, s.
        exact_intervals: how many (pair, interval) minima were computed
            exactly (the rest were pruned by the bounds).
    """

    distance_m: float
    pair: tuple[int, int]
    time_s: float
    exact_intervals: int


def separation_check(
    trajs: list[Trajectory], dt: float, required: float
) -> SeparationCheck:
    """Exact minimum pairwise distance in continuous time (module docstring)."""
    m = len(trajs)
    if m < 2:
        return SeparationCheck(math.inf, (-1, -1), 0.0, 0)
    i, j = all_pairs(m)
    pos = np.stack([t.position for t in trajs])
    vel = np.stack([t.velocity for t in trajs])
    acc = np.stack([t.accel for t in trajs])
    pairs = list(zip(i.tolist(), j.tolist(), strict=True))
    lower = pair_chord_distances(trajs, pairs, dt, list(acc))  # (P, N)
    nodes = np.linalg.norm(pos[i] - pos[j], axis=2)  # (P, N+1)
    upper = float(nodes.min())
    # the interval holding the closest node always passes: its bound is lower
    p, k = np.nonzero(lower <= max(upper, required))
    dist, tau = interval_distances(
        pos[i[p], k] - pos[j[p], k],
        vel[i[p], k] - vel[j[p], k],
        acc[i[p], k] - acc[j[p], k],
        dt,
    )
    best = int(np.argmin(dist))
    q = int(p[best])
    return SeparationCheck(
        float(dist[best]), (int(i[q]), int(j[q])),
        float(k[best] * dt + tau[best]), len(dist),
    )  # fmt: skip


def model_at_reference(
    m: Mission, ref: Trajectory, sigma: np.ndarray, rows: Rows, weight: float
) -> float:
    """A vehicle's subproblem objective at its own reference, m/s.

    ``fuel + weight * sum of the slacks the reference needs``: per keep-out
    interval the largest ``offset + |u + g| dt^2 / 8 - normal . r`` of its
    rows (`vehicle_program.Rows`), floored at 0. The predicted decrease of a
    step is this minus the subproblem's optimum (never negative: the
    reference is feasible in its own subproblem). A linearised keep-out
    can ask more of the reference than the merit's violation (a chord deep
    in an obstacle is pushed sideways), so this may exceed the reference's
    local merit.
    """
    fuel = m.dt * float(np.sum(sigma))
    if not rows.size:
        return fuel
    beta = own_bulges(m, ref)[rows.interval]
    need = rows.offset + beta - np.sum(rows.normal * ref.position[rows.node], axis=1)
    per_group = np.zeros(rows.groups)
    np.maximum.at(per_group, rows.group, need)
    return fuel + weight * float(np.sum(per_group))
