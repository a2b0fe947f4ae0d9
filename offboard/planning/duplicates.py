"""Duplicate constraints, merged before a program is built.

Two corridors that hold at the same nodes with the same bounds are one
constraint; so are two waypoints on the same node with the same position
(free components included). The program gets one block per distinct
constraint, named after the first of its copies (``corridor[0]`` for
2000 identical corridors), so a mission with 2000 copies of a corridor
plans as fast as with one, the same plan. The diagnosis drops only the
distinct ones (`offboard.planning.diagnosis`), and the checks between
nodes measure each once (`offboard.planning.checks`).
"""

from __future__ import annotations

from offboard.mission.model import Mission
from offboard.planning.grid import waypoint_node, window_span


def distinct_corridors(m: Mission) -> list[int]:
    """Indices of the corridors of ``m`` that are no copy of an earlier one.

    A copy holds at the same nodes (first and last) with the same bounds.
    """
    seen: set[tuple[int, int, bytes, bytes]] = set()
    keep = []
    for j, c in enumerate(m.corridors):
        first, last = window_span(c.start, c.end, m.dt, m.steps)
        if first > last:
            first, last = 1, 0  # no node: every empty window is one key
        key = (first, last, c.lower.tobytes(), c.upper.tobytes())
        if key not in seen:
            seen.add(key)
            keep.append(j)
    return keep


def distinct_waypoints(m: Mission) -> list[int]:
    """Indices of the waypoints of ``m`` that are no copy of an earlier one.

    A copy is on the same node with the same position, NaN (free)
    components in the same places.
    """
    seen: set[tuple[int, bytes]] = set()
    keep = []
    for j, w in enumerate(m.waypoints):
        key = (waypoint_node(w.time, m.dt), w.position.tobytes())
        if key not in seen:
            seen.add(key)
            keep.append(j)
    return keep
