"""Final-time searches: minimum feasible tf and free-final-time minimum fuel.

Both rescale the mission's timed constraints with tf (`Mission.with_tf`).

Minimum time: the bracket starts at a physical lower bound, the fastest
rest-free bang-bang motion of each axis on its own with the acceleration
bounds the thrust cone allows (`tf_lower_bound`). Any ZOH plan is also a
continuous plan with the same bounds, so no tf below it is feasible. The
first probe is at `FIRST_BRACKET` times the bound, the upper end then
doubles until feasible, and bisection stops when
``hi - lo <= tol * lo``: ``hi`` is feasible and ``hi <= (1 + tol) tf_min``.

Minimum fuel: fuel(tf) rises towards tf_min (saturated thrust) and towards
large tf (hover costs g per second): ``fuel >= |g| tf - |v_f - v_0|``, since
``dt sum u_k = v_f - v_0 - g tf``. So no tf beyond
``(fuel(tf_min) + |v_f - v_0|) / |g|`` can beat the plan at tf_min, which
closes the bracket for a golden-section search (fuel assumed unimodal in
tf, as it is on the thesis missions).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission

_GOLDEN = (math.sqrt(5) - 1) / 2
FIRST_BRACKET = 1.3
"""The minimum-time search's first probe, times `tf_lower_bound`.

The bound is usually close: tf_min / bound is 1.04 .. 1.5 on most shipped
and seeded generated missions (median about 1.2; 2.9 on table_4_1, whose
corridors the bound ignores). A first probe at 1.3 x the bound leaves a
bisection of [bound, 1.3 bound] when it is feasible (6 solves to 1 %
instead of 8 from [bound, 2 bound]); when it is not, the upper end doubles
from there as before (one solve more than starting at 2 x)."""


def axis_bounds(m: Mission) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis bounds on the vehicle's acceleration u + g, m/s^2."""
    v = m.vehicle
    lateral = v.rho2 * math.sin(v.tilt_max)
    lo = np.array([-lateral, -lateral, v.rho1 * math.cos(v.tilt_max)]) + m.gravity
    hi = np.array([lateral, lateral, v.rho2]) + m.gravity
    return lo, hi


def _reach_time(d: float, v0: float, a: float) -> float:
    """Smallest t >= 0 with v0 t + a t^2 / 2 = d (inf if never)."""
    if abs(a) < 1e-12:
        return d / v0 if v0 != 0 and d / v0 >= 0 else (0.0 if d == 0 else math.inf)
    disc = v0 * v0 + 2 * a * d
    if disc < 0:
        return math.inf
    roots = [(-v0 + s * math.sqrt(disc)) / a for s in (1.0, -1.0)]
    good = [t for t in roots if t >= -1e-12]
    return max(0.0, min(good)) if good else math.inf


def time_to_position(d: float, v0: float, lo: float, hi: float) -> float:
    """Least time to move ``d`` from speed ``v0``, final speed free, a in [lo, hi].

    The reachable displacements at t form [v0 t + lo t^2/2, v0 t + hi t^2/2];
    the answer is the first t at which d enters that interval.
    """
    t = min(_reach_time(d, v0, hi), _reach_time(d, v0, lo))
    return 0.0 if not math.isfinite(t) else t


def time_to_state(d: float, v0: float, v1: float, lo: float, hi: float) -> float:
    """Least time for a 1-D double integrator from (0, v0) to (d, v1), a in [lo, hi].

    Bang-bang with one switch: a1 for t1, then a2 for t2 (a1, a2 the two
    bounds in either order). Returns 0 when no candidate exists, which is
    still a valid lower bound.
    """
    if not lo < 0 < hi:
        return 0.0  # the one-switch solution is optimal only for lo < 0 < hi
    best = math.inf
    for a1, a2 in ((hi, lo), (lo, hi)):
        # (vs^2 - v0^2) / (2 a1) + (v1^2 - vs^2) / (2 a2) = d
        vs2 = (d + v0 * v0 / (2 * a1) - v1 * v1 / (2 * a2)) / (
            1 / (2 * a1) - 1 / (2 * a2)
        )
        if vs2 < 0:
            continue
        for vs in (math.sqrt(vs2), -math.sqrt(vs2)):
            t1, t2 = (vs - v0) / a1, (v1 - vs) / a2
            if t1 >= -1e-12 and t2 >= -1e-12:
                best = min(best, max(t1, 0.0) + max(t2, 0.0))
    return best if math.isfinite(best) else 0.0


def tf_lower_bound(m: Mission) -> float:
    """A final time below which ``m`` is certainly infeasible, s.

    The max over axes of: start to final state; start to the first
    waypoint (its speed free) over that waypoint's share of tf; the last
    waypoint to the final state (run backwards) over its share.
    """
    lo, hi = axis_bounds(m)
    p0, v0, pf, vf = (
        m.start_position,
        m.start_velocity,
        m.final_position,
        m.final_velocity,
    )
    bound = max(
        time_to_state(pf[i] - p0[i], v0[i], vf[i], lo[i], hi[i]) for i in range(3)
    )
    if not m.waypoints:
        return bound
    first = min(m.waypoints, key=lambda w: w.time)
    last = max(m.waypoints, key=lambda w: w.time)
    share_first, share_last = first.time / m.tf, 1 - last.time / m.tf
    for i in range(3):
        if share_first > 0 and not np.isnan(first.position[i]):
            t = time_to_position(first.position[i] - p0[i], v0[i], lo[i], hi[i])
            bound = max(bound, t / share_first)
        if share_last > 0 and not np.isnan(last.position[i]):
            # run backwards in time: from (pf, -vf) to the waypoint
            t = time_to_position(last.position[i] - pf[i], -vf[i], lo[i], hi[i])
            bound = max(bound, t / share_last)
    return bound


@dataclass(frozen=True)
class SearchResult:
    """A tf search: the chosen tf, its probe result, and the solve count."""

    tf: float
    result: object
    solves: int


Probe = Callable[[Mission], object | None]
"""Plans ``m`` at its tf; returns a result, or None when infeasible."""


def min_time(m: Mission, probe: Probe, tol: float = 0.01) -> SearchResult | None:
    """Smallest feasible tf to within ``tol`` (relative); None if none <= 100 tf.

    The returned result is the probe at the returned (feasible) tf.
    """
    lo = max(tf_lower_bound(m), 1e-3 * m.tf)
    hi, solves = FIRST_BRACKET * lo, 1
    best = probe(m.with_tf(hi))
    while best is None:
        lo, hi, solves = hi, 2 * hi, solves + 1
        if hi > 100 * max(m.tf, lo):
            return None
        best = probe(m.with_tf(hi))
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        result, solves = probe(m.with_tf(mid)), solves + 1
        if result is None:
            lo = mid
        else:
            hi, best = mid, result
    return SearchResult(hi, best, solves)


def min_fuel(
    m: Mission,
    probe: Probe,
    fuel: Callable[[object], float],
    tol: float = 0.01,
) -> SearchResult | None:
    """The tf of least fuel to within ``tol`` (golden section), or None."""
    start = min_time(m, probe, tol)
    if start is None:
        return None
    g = float(np.linalg.norm(m.gravity))
    dv = float(np.linalg.norm(m.final_velocity - m.start_velocity))
    a, b = start.tf, max((fuel(start.result) + dv) / g, start.tf)
    solves = start.solves
    cache: dict[float, tuple[float, object]] = {
        start.tf: (fuel(start.result), start.result)
    }

    def f(tf: float) -> float:
        nonlocal solves
        if tf not in cache:
            result = probe(m.with_tf(tf))
            solves += 1
            cache[tf] = (math.inf if result is None else fuel(result), result)
        return cache[tf][0]

    c, d = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
    while b - a > tol * a:
        if f(c) <= f(d):
            b, d = d, c
            c = b - _GOLDEN * (b - a)
        else:
            a, c = c, d
            d = a + _GOLDEN * (b - a)
    tf_best = min(cache, key=lambda tf: cache[tf][0])
    return SearchResult(tf_best, cache[tf_best][1], solves)
