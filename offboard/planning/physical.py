"""What the thrust and tilt limits forbid, proven without a solver.

Every check is a necessary condition of the relaxed (convex) problem the
planner solves, so a mission it flags is infeasible for the planner and
for the vehicle alike; one it passes may still be infeasible (the solver
decides). A check claims infeasibility only beyond a relative `TOL` of
1e-6, far above the solver's 1e-8, so it never refuses a mission the
solver would plan.

1. **Mean thrust.** The exact zero-order hold gives ``dt sum_k u_k = v_N -
   v_0 - g tf``: the mean input ``U = (v_f - v_0) / tf - g`` is fixed by
   the end velocities. Every ``u_k`` lies in the relaxed thrust set
   ``{|u| <= rho2, u_z >= |u| cos(tilt), u_z >= rho1 cos(tilt)}``, which
   is convex, so ``U`` must too:

   - ``|U| <= rho2``: at rest at both ends ``U = -g``, so ``thrust_max``
     must exceed the weight, or the vehicle cannot hover;
   - ``U_z >= rho1 cos(tilt)``: ``thrust_min`` tilted to the limit must
     lift less than the weight, or the vehicle can neither hold its
     altitude nor descend;
   - ``U_z >= |U| cos(tilt)``: the mean thrust tilts no further than the
     limit (a lateral final velocity too high for tf).

2. **Reach.** Per axis, the acceleration ``u + g`` lies in ``[lo, hi]``
   (`min_time.axis_bounds`: laterally ``+-rho2 sin(tilt)``, vertically
   ``rho1 cos(tilt) - |g| .. rho2 - |g|``). A ZOH plan is a continuous
   trajectory with such accelerations, so a 1-D double integrator's least
   time bounds the time any plan needs: from the start to a waypoint's
   node or a corridor's first node (speed free there), from a waypoint's
   node or a corridor's last node to the final state (run backwards), and
   from the start to the final state (both velocities fixed).

With both ends at the same velocity the mean-thrust checks hold at every
tf; otherwise they, and the reach checks, hold at the mission's tf only,
so they run for a fixed tf (``timed`` conflicts: the diagnosis adds the
minimum feasible tf).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from offboard.mission.model import Mission, TimeMode
from offboard.planning.conflict import Conflict
from offboard.planning.duplicates import distinct_corridors, distinct_waypoints
from offboard.planning.grid import waypoint_node, window_span
from offboard.planning.min_time import axis_bounds, time_to_position, time_to_state

TOL = 1e-6
"""Relative margin by which a bound must be exceeded to claim infeasibility."""
_AXES = "xyz"


def physical_conflicts(m: Mission) -> list[Conflict]:
    """The physical conflicts of ``m``: at most one of each kind (module docstring).

    O(waypoints + corridors), no solver.
    """
    found = [mean_thrust_conflict(m)]
    if m.time_mode is TimeMode.FIXED:
        targets = list(_targets(m))
        bounds = _float_bounds(m)
        found += [
            next(_reach_targets(m, targets, bounds), None),
            next(_reach_final(m, targets, bounds), None),
            _start_to_final(m, bounds),
        ]
    return [c for c in found if c is not None]


def _float_bounds(m: Mission) -> tuple[list[float], list[float]]:
    """`axis_bounds` as Python floats (the checks are scalar arithmetic)."""
    lo, hi = axis_bounds(m)
    return lo.tolist(), hi.tolist()


def mean_thrust_conflict(m: Mission) -> Conflict | None:
    """The mean input ``U`` outside the relaxed thrust set, or None (check 1)."""
    v = m.vehicle
    dv = m.final_velocity - m.start_velocity
    timed = bool(np.any(dv))
    if timed and m.time_mode is not TimeMode.FIXED:
        return None  # U depends on the tf the search will try
    u = dv / m.tf - m.gravity
    size, weight = float(np.linalg.norm(u)), v.mass * float(np.linalg.norm(m.gravity))
    cos_tilt, deg = math.cos(v.tilt_max), math.degrees(v.tilt_max)
    needs = (
        f"reaching the final velocity {_vec(m.final_velocity)} m/s from "
        f"{_vec(m.start_velocity)} m/s in {m.tf:g} s takes a mean thrust of"
    )
    if size > v.rho2 * (1 + TOL):
        reason = (
            f"{needs} {v.mass * size:.4g} N, more than thrust_max = {v.thrust_max:g} N"
            if timed
            else f"thrust_max = {v.thrust_max:g} N is below the weight, mass x |g| "
            f"= {weight:.4g} N: the vehicle cannot hover, at any final time"
        )
        return Conflict(("thrust_max", "final"), reason, timed)
    lift = v.thrust_min * cos_tilt
    if u[2] < v.rho1 * cos_tilt - TOL * max(v.rho1, size):
        reason = (
            f"{needs} {v.mass * u[2]:.4g} N upwards, but thrust_min = "
            f"{v.thrust_min:g} N tilted to the limit (tilt_max_deg = {deg:g}) still "
            f"lifts {lift:.4g} N"
            if timed
            else f"thrust_min = {v.thrust_min:g} N tilted to the limit (tilt_max_deg "
            f"= {deg:g}) still lifts {lift:.4g} N, more than the weight, mass x |g| "
            f"= {weight:.4g} N: the vehicle can neither hold its altitude nor "
            "descend, at any final time"
        )
        return Conflict(("thrust_min", "pointing", "final"), reason, timed)
    if size * cos_tilt - u[2] > TOL * size:
        tilt = math.degrees(math.atan2(float(np.linalg.norm(u[:2])), float(u[2])))
        reason = (
            f"{needs} {v.mass * size:.4g} N tilted {tilt:.4g} deg from vertical, "
            f"more than tilt_max_deg = {deg:g}"
        )
        return Conflict(("pointing", "final"), reason, timed)
    return None


def _targets(m: Mission) -> Iterator[tuple[str, int, int, list, list]]:
    """(group, first node, last node, lower, upper) of each distinct constraint.

    A waypoint is the box ``position .. position`` on its fixed components
    (the free ones unbounded) at its one node; a corridor is its box over
    the nodes of its window.
    """
    for j in distinct_waypoints(m):
        w = m.waypoints[j]
        k = waypoint_node(w.time, m.dt)
        lo = np.where(np.isnan(w.position), -np.inf, w.position)
        hi = np.where(np.isnan(w.position), np.inf, w.position)
        yield f"waypoint[{j}]", k, k, lo.tolist(), hi.tolist()
    for j in distinct_corridors(m):
        c = m.corridors[j]
        first, last = window_span(c.start, c.end, m.dt, m.steps)
        if first <= last:
            yield f"corridor[{j}]", first, last, c.lower.tolist(), c.upper.tolist()


_Target = tuple[str, int, int, list[float], list[float]]
_Bounds = tuple[list[float], list[float]]


def _reach_targets(
    m: Mission, targets: list[_Target], bounds: _Bounds
) -> Iterator[Conflict]:
    """Waypoints and corridors too far from the start for their first node."""
    lo, hi = bounds
    p0, v0 = m.start_position.tolist(), m.start_velocity.tolist()
    for group, k, _, lower, upper in targets:
        if k <= 0:  # node 0 is the start's: the geometric checks cover it
            continue
        given = k * m.dt
        limit = given * (1 + TOL)
        for i in range(3):
            d = _to_interval(p0[i], lower[i], upper[i])
            if d and (need := time_to_position(d, v0[i], lo[i], hi[i])) > limit:
                what = f"between the start and node {k} (t = {given:.4g} s)"
                yield _reach_conflict(m, (group,), what, (i, d, given, need))


def _reach_final(
    m: Mission, targets: list[_Target], bounds: _Bounds
) -> Iterator[Conflict]:
    """Waypoints and corridors too far from the final state after their last node."""
    lo, hi = bounds
    n = m.steps
    pf, vf = m.final_position.tolist(), m.final_velocity.tolist()
    for group, _, k, lower, upper in targets:
        if k >= n:  # node N is the final state's: the geometric checks cover it
            continue
        given = (n - k) * m.dt
        limit = given * (1 + TOL)
        for i in range(3):
            d = _to_interval(pf[i], lower[i], upper[i])
            if d and (need := time_to_position(d, -vf[i], lo[i], hi[i])) > limit:
                what = f"between node {k} (t = {k * m.dt:.4g} s) and the final state"
                yield _reach_conflict(m, (group, "final"), what, (i, d, given, need))


def _start_to_final(m: Mission, bounds: _Bounds) -> Conflict | None:
    """A start-to-final motion no acceleration within the limits does in tf."""
    lo, hi = bounds
    p0, pf = m.start_position.tolist(), m.final_position.tolist()
    v0s, v1s = m.start_velocity.tolist(), m.final_velocity.tolist()
    for i in range(3):
        d, v0, v1 = pf[i] - p0[i], v0s[i], v1s[i]
        need = time_to_state(d, v0, v1, lo[i], hi[i])
        if need > m.tf * (1 + TOL):
            what = f"between the start and the final state ({v0:g} to {v1:g} m/s)"
            return _reach_conflict(m, ("final",), what, (i, d, m.tf, need))
    return None


def _to_interval(x: float, lower: float, upper: float) -> float:
    """The signed distance from ``x`` to ``[lower, upper]``, m (0 inside)."""
    if x < lower:
        return float(lower - x)
    if x > upper:
        return float(upper - x)
    return 0.0


def _reach_conflict(
    m: Mission,
    groups: tuple[str, ...],
    what: str,
    motion: tuple[int, float, float, float],
) -> Conflict:
    """The conflict of a motion too long for its time (check 2).

    Args:
        m: the mission.
        groups: the mission's groups that fix the motion's ends.
        what: which stretch of the flight, for the message.
        motion: (axis, displacement m, time given s, least time needed s).
    """
    axis, d, given, need = motion
    lo, hi = axis_bounds(m)
    if axis < 2:
        limits = ("pointing", "thrust_max")
    else:
        limits = ("thrust_max",) if d > 0 else ("thrust_min", "pointing")
    reason = (
        f"{what}, {_AXES[axis]} must change by {d:.4g} m in {given:.4g} s, which "
        f"takes at least {need:.4g} s at the accelerations the thrust and tilt "
        f"limits allow ({lo[axis]:.4g} .. {hi[axis]:.4g} m/s^2 in {_AXES[axis]}, "
        "gravity included)"
    )
    return Conflict(limits + groups, reason, timed=True)


def _vec(a: np.ndarray) -> str:
    return "[" + ", ".join(f"{x:g}" for x in a) + "]"
