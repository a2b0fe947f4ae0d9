"""Why a mission is infeasible, in terms an operator can act on.

Two stages. First, exact checks that need no solver: a corridor that
excludes the start or final position at t = 0 or tf, a waypoint outside a
corridor active at its node, two waypoints on one node, boxes with an empty
intersection, and what the thrust and tilt limits forbid
(`offboard.planning.physical`: a vehicle that cannot hover or descend, a
motion too long for its time), each explained in physical terms. Copies
of a waypoint or corridor are checked and dropped once
(`offboard.planning.duplicates`). Then a deletion filter over the
constraint groups (thrust limits, pointing, room, final state, each
corridor and waypoint): drop a group; if the rest is still infeasible it
stays dropped, otherwise it is part of the conflict. What remains is a
minimal conflicting set. The physical groups are tried first, so the blame
lands on the mission's own waypoints and corridors when they suffice. When
the thrust limits are in the conflict, the minimum feasible tf of the
mission is reported too.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission, TimeMode
from offboard.planning.conflict import Conflict
from offboard.planning.duplicates import distinct_corridors, distinct_waypoints
from offboard.planning.grid import waypoint_node, window_span
from offboard.planning.physical import physical_conflicts

Feasible = Callable[[Mission, frozenset[str]], bool]
"""True when ``m`` without the groups given is feasible."""

PHYSICAL_GROUPS = ("thrust_max", "pointing", "thrust_min", "room", "final")


@dataclass(frozen=True)
class Diagnosis:
    """The conflicting constraint groups and what to do about them.

    Attributes:
        blocks: names of the conflicting groups ("waypoint[0]", "room",
            "thrust_max", "pointing", "final", "corridor[1]", ...).
        message: one paragraph for the operator.
        tf_min: minimum feasible tf of the mission, s, when time is the
            issue; None otherwise (or when no tf makes it feasible).
        solves: feasibility solves spent on the diagnosis.
    """

    blocks: tuple[str, ...]
    message: str
    tf_min: float | None = None
    solves: int = 0

    def as_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        return {
            "blocks": list(self.blocks),
            "message": self.message,
            "tf_min": self.tf_min,
        }


def describe(m: Mission, group: str) -> str:
    """A human name for a constraint group of ``m``."""
    v = m.vehicle
    if group.startswith("waypoint["):
        j = int(group[9:-1])
        w = m.waypoints[j]
        k = waypoint_node(w.time, m.dt)
        return f"{group} '{w.name}' ({_vec(w.position)} at t = {w.time:g} s, node {k})"
    if group.startswith("corridor["):
        c = m.corridors[int(group[9:-1])]
        return (
            f"{group} '{c.name}' ({_vec(c.lower)} .. {_vec(c.upper)} "
            f"for {c.start:g} <= t <= {c.end:g} s)"
        )
    return {
        "thrust_max": f"the thrust limit thrust_max = {v.thrust_max:g} N",
        "thrust_min": f"the thrust floor thrust_min = {v.thrust_min:g} N",
        "pointing": f"the tilt limit tilt_max_deg = {math.degrees(v.tilt_max):g}",
        "room": f"the room {_vec(m.room_lower)} .. {_vec(m.room_upper)}",
        "final": f"the final state (position {_vec(m.final_position)}, "
        f"velocity {_vec(m.final_velocity)})",
        "start": f"the start state (position {_vec(m.start_position)}, "
        f"velocity {_vec(m.start_velocity)})",
    }.get(group, group)


def _vec(a: np.ndarray) -> str:
    return "[" + ", ".join("free" if not np.isfinite(x) else f"{x:g}" for x in a) + "]"


def _outside(p: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    fixed = ~np.isnan(p)
    return bool(np.any((p[fixed] < lower[fixed]) | (p[fixed] > upper[fixed])))


def static_conflicts(m: Mission) -> list[Conflict]:
    """Conflicts provable without a solver: the geometric, then the physical ones."""
    found = [Conflict(groups) for groups in _geometric_conflicts(m)]
    return found + physical_conflicts(m)


def _geometric_conflicts(m: Mission) -> list[tuple[str, ...]]:
    """Boxes and points that do not meet, as tuples of group names."""
    n = m.steps
    found: list[tuple[str, ...]] = []
    corridors = distinct_corridors(m)
    span = {j: window_span(c.start, c.end, m.dt, n)
            for j in corridors for c in (m.corridors[j],)}  # fmt: skip

    def holds(j: int, k: int) -> bool:  # corridor j holds at node k
        return span[j][0] <= k <= span[j][1]

    for jj, j in enumerate(corridors):
        c = m.corridors[j]
        first, last = span[j]
        if holds(j, 0) and _outside(m.start_position, c.lower, c.upper):
            found.append((f"corridor[{j}]", "start"))
        if holds(j, n) and _outside(m.final_position, c.lower, c.upper):
            found.append((f"corridor[{j}]", "final"))
        if max(first, 1) <= min(last, n - 1) and np.any(
            np.maximum(c.lower, m.room_lower) > np.minimum(c.upper, m.room_upper)
        ):
            found.append((f"corridor[{j}]", "room"))
        for i in corridors[:jj]:
            if max(first, span[i][0]) <= min(last, span[i][1]) and np.any(
                np.maximum(c.lower, m.corridors[i].lower)
                > np.minimum(c.upper, m.corridors[i].upper)
            ):
                found.append((f"corridor[{i}]", f"corridor[{j}]"))
    waypoints = distinct_waypoints(m)
    for jj, j in enumerate(waypoints):
        w = m.waypoints[j]
        k = waypoint_node(w.time, m.dt)
        ends = {0: ("start", m.start_position), n: ("final", m.final_position)}
        if k in ends and _outside(w.position, ends[k][1], ends[k][1]):
            found.append((f"waypoint[{j}]", ends[k][0]))
        for i in corridors:
            c = m.corridors[i]
            if holds(i, k) and _outside(w.position, c.lower, c.upper):
                found.append((f"waypoint[{j}]", f"corridor[{i}]"))
        for i in waypoints[:jj]:
            other = m.waypoints[i]
            both = ~np.isnan(w.position) & ~np.isnan(other.position)
            if waypoint_node(other.time, m.dt) == k and np.any(
                w.position[both] != other.position[both]
            ):
                found.append((f"waypoint[{i}]", f"waypoint[{j}]"))
    return found


def candidate_groups(m: Mission) -> list[str]:
    """The groups a deletion filter may drop, physical ones first.

    Only the first of identical corridors or waypoints: the program has
    no block for the others (`offboard.planning.duplicates`).
    """
    return (
        list(PHYSICAL_GROUPS)
        + [f"corridor[{j}]" for j in distinct_corridors(m)]
        + [f"waypoint[{j}]" for j in distinct_waypoints(m)]
    )


def deletion_filter(
    m: Mission, feasible: Feasible, groups: Iterable[str]
) -> tuple[list[str], int]:
    """A minimal set of groups that is infeasible together, and the solves spent.

    Assumes ``m`` with every group is infeasible.
    """
    dropped: set[str] = set()
    keep: list[str] = []
    solves = 0
    for g in groups:
        solves += 1
        if feasible(m, frozenset(dropped | {g})):
            keep.append(g)
        else:
            dropped.add(g)
    return keep, solves


def diagnose(
    m: Mission,
    feasible: Feasible,
    tf_min: Callable[[Mission], float | None],
) -> Diagnosis:
    """Explain why ``m`` (infeasible as given) is infeasible."""
    conflicts = static_conflicts(m)
    if conflicts:
        return _explain(m, conflicts, tf_min)
    keep, solves = deletion_filter(m, feasible, candidate_groups(m))
    if not keep:
        keep = ["start"]  # dynamics and start alone cannot be infeasible; be safe
    text = " together with ".join(describe(m, g) for g in keep)
    message = f"mission '{m.name}' is infeasible at tf = {m.tf:g} s: {text}"
    best = None
    if set(keep) & {"thrust_max", "pointing", "thrust_min"}:
        best = tf_min(m)
        if best is None:
            message += "; no final time makes it feasible"
        else:
            message += f"; the minimum feasible tf for this mission is {best:.4g} s"
    return Diagnosis(tuple(keep), message + ".", best, solves)


def explain_static(m: Mission) -> Diagnosis | None:
    """The diagnosis of the conflicts of ``m`` proven without a solver, or None.

    No final time is searched: a swarm's members share one tf, which is
    not one vehicle's to change (`offboard.planning.nonconvex.swarm`).
    """
    conflicts = static_conflicts(m)
    return _explain(m, conflicts, None) if conflicts else None


def _explain(
    m: Mission,
    conflicts: list[Conflict],
    tf_min: Callable[[Mission], float | None] | None,
) -> Diagnosis:
    """The diagnosis of conflicts proven without a solver.

    A geometric conflict reads "A conflicts with B"; a physical one names
    its groups and says why. When every one depends on the final time (and
    the mission's tf is fixed), the minimum feasible tf is reported as the
    deletion filter's diagnoses do; one that holds at every tf (a vehicle
    that cannot hover, a corridor that excludes the start) leaves no tf to
    search for, so none is searched (a search would try ever longer tf up
    to absurd ones), and only those are told. Without ``tf_min`` no tf
    is searched.
    """
    conflicts = [c for c in conflicts if not c.timed] or conflicts
    blocks = tuple(dict.fromkeys(g for c in conflicts for g in c.blocks))
    parts = "; ".join(
        f"{' together with '.join(describe(m, g) for g in c.blocks)}: {c.reason}"
        if c.reason
        else " conflicts with ".join(describe(m, g) for g in c.blocks)
        for c in conflicts
    )
    timed = all(c.timed for c in conflicts)
    at = f" at tf = {m.tf:g} s" if timed else ""
    message = f"mission '{m.name}' is infeasible{at}: {parts}"
    best = None
    if timed and tf_min is not None and m.time_mode is TimeMode.FIXED:
        best = tf_min(m)
        if best is None:
            message += "; no final time makes it feasible"
        else:
            message += f"; the minimum feasible tf for this mission is {best:.4g} s"
    return Diagnosis(blocks, message + ".", best)
