"""Infeasible missions are detected and diagnosed, never planned."""

import dataclasses

import numpy as np
import pytest
from cvxpy_oracle import solve_vectorised

import offboard
from offboard.mission.model import Corridor, TimeMode, Waypoint

BASE = offboard.load_mission("table_4_2")


def diagnosis_of(m) -> offboard.Diagnosis:
    with pytest.raises(offboard.InfeasibleMission) as info:
        offboard.plan(m)
    assert str(info.value) == info.value.diagnosis.message
    return info.value.diagnosis


def test_too_short_tf_names_the_thrust_limits_and_the_minimum_tf():
    """A tf below the minimum: a thrust/tilt group is blamed and tf_min given."""
    m = BASE.with_tf(1.0)
    assert solve_vectorised(m).status == "infeasible"
    d = diagnosis_of(m)
    assert set(d.blocks) & {"thrust_max", "pointing"}
    assert "waypoint[0]" in d.blocks
    minimum = offboard.plan(dataclasses.replace(BASE, time_mode=TimeMode.MIN_TIME))
    assert d.tf_min == pytest.approx(minimum.tf, rel=1e-9)
    # within the search's 1 % above the true minimum, 1.5409 s at N = 50
    # (shared/notes/solvers.md, a bisection to 0.01 %)
    assert 1.5405 <= d.tf_min <= 1.01 * 1.5409
    assert "minimum feasible tf" in d.message and f"{d.tf_min:.3f} s" in d.message


def test_waypoint_outside_a_corridor_is_caught_without_a_solver():
    """A waypoint outside the corridor active at its node: both named."""
    m = dataclasses.replace(
        BASE,
        corridors=(
            Corridor(1.0, 3.0, np.array([0.5, -np.inf, -np.inf]), np.full(3, np.inf)),
        ),
    )
    d = diagnosis_of(m)
    assert d.blocks == ("waypoint[0]", "corridor[0]")
    assert d.solves == 0
    assert "conflicts with" in d.message


def test_corridor_excluding_the_start_is_named():
    """A corridor active at t = 0 that excludes the start position."""
    m = dataclasses.replace(
        BASE,
        waypoints=(),
        corridors=(Corridor(0.0, 1.0, np.array([0.0, -2, 0]), np.array([2, 2, 3.0])),),
    )
    assert diagnosis_of(m).blocks == ("corridor[0]", "start")


def test_disjoint_overlapping_corridors_are_named():
    """Two corridors sharing a node with an empty intersection."""
    m = dataclasses.replace(
        BASE,
        waypoints=(),
        corridors=(
            Corridor(1.0, 2.0, np.full(3, -np.inf), np.array([0.0, np.inf, np.inf])),
            Corridor(2.0, 3.0, np.array([0.5, -np.inf, -np.inf]), np.full(3, np.inf)),
        ),
    )
    assert diagnosis_of(m).blocks == ("corridor[0]", "corridor[1]")


def test_two_waypoints_on_one_node_disagreeing():
    """Two waypoints rounding to one node with different positions."""
    m = dataclasses.replace(
        BASE,
        waypoints=(
            Waypoint(2.0, np.array([0.0, -1.0, 1.5])),
            Waypoint(2.01, np.array([0.5, -1.0, 1.5])),
        ),
    )
    assert diagnosis_of(m).blocks == ("waypoint[0]", "waypoint[1]")


def test_unreachable_final_velocity_blames_the_final_state():
    """A final speed the room cannot accommodate: the final state is named."""
    m = dataclasses.replace(BASE, final_velocity=np.array([40.0, 0.0, 0.0]))
    assert solve_vectorised(m).status == "infeasible"
    d = diagnosis_of(m)
    assert "final" in d.blocks
    assert "the final state" in d.message


def test_low_ceiling_corridor_conflict_found_by_the_solver():
    """Conflict only dynamics reveal: corridor forces a dive the waypoint forbids."""
    m = dataclasses.replace(
        BASE,
        corridors=(
            Corridor(1.84, 1.84, np.full(3, -np.inf), np.array([np.inf, np.inf, 0.2])),
        ),
    )
    assert solve_vectorised(m).status == "infeasible"
    d = diagnosis_of(m)
    assert "corridor[0]" in d.blocks and "waypoint[0]" in d.blocks
    assert d.solves > 0


def test_min_time_of_an_impossible_mission_says_no_tf_helps():
    """No tf makes a mission with contradictory constraints feasible."""
    m = dataclasses.replace(
        BASE,
        time_mode=TimeMode.MIN_TIME,
        corridors=(
            Corridor(1.0, 3.0, np.array([0.5, -np.inf, -np.inf]), np.full(3, np.inf)),
        ),
    )
    d = diagnosis_of(m)
    assert d.tf_min is None
    assert "waypoint[0]" in d.blocks


def test_qp_backend_failure_is_diagnosed_with_the_socp():
    """The QP's inner thrust set can fail where the SOCP succeeds: said so."""
    minimum = offboard.plan(dataclasses.replace(BASE, time_mode=TimeMode.MIN_TIME))
    m = BASE.with_tf(minimum.tf)  # thrust-saturated: the inner polytope is too small
    settings = offboard.PlannerSettings(backend="qpsolvers", azimuth_facets=4)
    with pytest.raises(offboard.InfeasibleMission) as info:
        offboard.plan(m, settings)
    assert info.value.diagnosis.blocks == ("thrust_facets",)
    assert "polyhedral" in info.value.diagnosis.message
