"""Identical constraints merged: copies plan as one, and are blamed as one.

`offboard.planning.duplicates` keeps the first of corridors that hold at
the same nodes with the same bounds, and of waypoints on the same node with
the same position. The plan with copies is checked against the CVXPY
oracle given every copy (it merges nothing), so merging never changes the
answer.
"""

import dataclasses

import numpy as np
import pytest
from cvxpy_oracle import solve_vectorised

import offboard
from offboard.mission.model import Corridor, Waypoint
from offboard.planning.diagnosis import candidate_groups, static_conflicts
from offboard.planning.duplicates import distinct_corridors, distinct_waypoints

BASE = offboard.load_mission("table_4_2")
FREE = np.inf


def _box(start, end, lower, upper) -> Corridor:
    return Corridor(start, end, np.array(lower, float), np.array(upper, float))


def test_corridors_on_the_same_nodes_with_the_same_bounds_are_one():
    dt = BASE.dt  # 0.08 s
    a = _box(0.0, 2.0, [-2, -2, 0], [2, 2, 3])
    same_nodes = _box(0.01, 2.05, [-2, -2, 0], [2, 2, 3])  # nodes 1..25 vs 0..25
    exact = _box(0.0, 2.0, [-2, -2, 0], [2, 2, 3])
    other = _box(0.0, 2.0, [-2, -2, 0], [2, 2, 2.9])
    m = dataclasses.replace(BASE, corridors=(a, exact, same_nodes, other, a))
    assert distinct_corridors(m) == [0, 2, 3]
    shifted = _box(dt * 0.4, 2.0 + dt * 0.4, [-2, -2, 0], [2, 2, 3])
    m = dataclasses.replace(BASE, corridors=(a, shifted))
    assert distinct_corridors(m) == [0, 1]  # nodes 0..25 vs 1..25


def test_waypoints_on_the_same_node_and_position_are_one():
    p = np.array([0.0, -1.0, np.nan])
    m = dataclasses.replace(
        BASE,
        waypoints=(
            Waypoint(2.0, p),
            Waypoint(2.01, p.copy()),  # node 25 too
            Waypoint(2.0, np.array([0.0, -1.0, 1.5])),  # z fixed: another one
            Waypoint(2.0, np.array([np.nan, -1.0, 0.0])),  # free elsewhere
            Waypoint(2.5, p.copy()),
        ),
    )
    assert distinct_waypoints(m) == [0, 2, 3, 4]


@pytest.mark.parametrize("copies", [1, 12])
def test_copies_plan_as_the_oracle_with_every_copy(copies):
    """Merged or not, the same optimum: the oracle gets every copy."""
    corridor = _box(1.0, 3.0, [-2, -2, 0], [2, 2, 1.7])
    m = dataclasses.replace(
        BASE,
        corridors=(corridor,) * copies,
        waypoints=BASE.waypoints * copies,
    )
    p = offboard.plan(m)
    oracle = solve_vectorised(m)
    assert oracle.status == "optimal"
    assert p.fuel == pytest.approx(oracle.objective, rel=1e-6)
    by_block = p.intersample.by_block
    assert set(by_block) == {"room"} | {f"corridor[{j}]" for j in range(copies)}
    assert {by_block[f"corridor[{j}]"] for j in range(copies)} == {
        by_block["corridor[0]"]
    }


def test_two_thousand_copies_are_one_candidate_of_the_diagnosis():
    """An infeasible mission with 2000 copies of the culprit: blamed once."""
    low = _box(1.0, 3.0, [-FREE, -FREE, 0], [FREE, FREE, 1.2])
    m = dataclasses.replace(BASE, corridors=(low,) * 2000)
    groups = candidate_groups(m)
    assert [g for g in groups if g.startswith("corridor")] == ["corridor[0]"]
    assert [c.blocks for c in static_conflicts(m)] == [("waypoint[0]", "corridor[0]")]
    with pytest.raises(offboard.InfeasibleMission) as info:
        offboard.plan(m)
    assert info.value.diagnosis.blocks == ("waypoint[0]", "corridor[0]")
    assert "corridor[1]" not in info.value.diagnosis.message
