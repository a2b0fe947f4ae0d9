"""Keep-out obstacles by sequential convex programming (single vehicle)."""

import dataclasses
import json
import math
import textwrap
import tomllib

import cvxpy as cp
import numpy as np
import pytest

from offboard.cli.main import main
from offboard.mission.file import load_mission, mission_from_dict
from offboard.mission.model import Corridor, MissionError
from offboard.mission.obstacles import Box, Cylinder
from offboard.planning import plan
from offboard.planning.backends.clarabel_ import solve_clarabel
from offboard.planning.nonconvex.scp import ScpSettings, initial_guesses
from offboard.planning.nonconvex.stack import StackedProgram, keepout_halfspaces

TOL = 1e-6
RADIUS = 0.5  # m: a trust region the first step clears the box within (no slack)


def dense_clearance(p, obstacle, per_interval: int = 400) -> float:
    """Smallest signed distance of the continuous plan, sampled densely."""
    t = np.linspace(0.0, p.tf, p.steps * per_interval + 1)
    pos, _, _ = p.sample(t)
    return float(np.min(obstacle.signed_distance(pos)))


@pytest.fixture(scope="module")
def box_plan():
    m = load_mission("box_obstacle")
    return m, plan(m)


def test_box_obstacle_converges_and_clears_between_nodes(box_plan):
    m, p = box_plan
    s = p.stats
    assert s.converged and 1 <= s.scp_iterations < ScpSettings().max_iterations
    box = m.obstacles[0]
    assert dense_clearance(p, box) >= 0.0
    assert s.worst_clearance_m >= 0.0
    assert abs(s.worst_clearance_m - dense_clearance(p, box)) <= 2 * (
        s.clearance_resolution_m + 1e-6
    )
    assert max(s.lossless_gaps) <= TOL and p.lossless_gap <= TOL
    assert len(s.lossless_gaps) == s.scp_iterations
    np.testing.assert_allclose(p.position[0], m.start_position, atol=TOL)
    np.testing.assert_allclose(p.position[-1], m.final_position, atol=TOL)
    free = plan(dataclasses.replace(m, obstacles=()))
    assert dense_clearance(free, box) < 0  # the obstacle is in the way
    assert p.fuel > free.fuel
    assert np.all(p.position[:, 1][np.abs(p.position[:, 0]) <= 0.3] > 0.3)  # north


def test_box_fuel_matches_a_hand_made_corridor(box_plan):
    """Within 1 % of the corridor plan of the same route (north of the box)."""
    m, p = box_plan
    inf = math.inf
    north = Corridor(1.3, 2.7, np.array([-inf, 0.31, -inf]), np.full(3, inf))
    corridor = dataclasses.replace(m, obstacles=(), corridors=(north,))
    ref = plan(corridor)
    assert dense_clearance(ref, m.obstacles[0]) >= 0.0  # the corridor clears it
    assert abs(p.fuel - ref.fuel) <= 0.01 * ref.fuel


def test_cylinder_on_the_straight_line_is_passed_on_the_right():
    """A cylinder centred on the line: the tie goes right of travel (-y)."""
    m = load_mission("box_obstacle")
    cyl = Cylinder([0.0, 0.0], 0.4, 0.0, 3.0)
    m = dataclasses.replace(m, obstacles=(cyl,))
    p = plan(m)
    assert p.stats.converged
    assert dense_clearance(p, cyl) >= 0.0
    assert p.lossless_gap <= TOL and max(p.stats.lossless_gaps) <= TOL
    mid = p.position[p.steps // 2]
    assert mid[1] < -0.4  # travelling +x, right is -y
    again = plan(m)
    np.testing.assert_array_equal(again.position, p.position)  # deterministic


def test_low_box_is_flown_over_or_around_and_cleared():
    m = load_mission("box_obstacle")
    box = Box([-0.3, -1.0, 0.0], [0.3, 1.0, 1.2])
    p = plan(dataclasses.replace(m, obstacles=(box,)))
    assert p.stats.converged and dense_clearance(p, box) >= 0.0


def _oracle_subproblem(m, halfspaces, ref, radius):
    """The SCP subproblem in full state with CVXPY, written independently."""
    n, dt = m.steps, m.dt
    g, v = m.gravity, m.vehicle
    x = cp.Variable((n + 1, 6))
    u = cp.Variable((n, 3))
    sigma = cp.Variable(n)
    r = x[:, :3]
    eye = np.eye(3)
    a_mat = np.block([[eye, dt * eye], [np.zeros((3, 3)), eye]])
    b_mat = np.vstack([dt * dt / 2 * eye, dt * eye])
    cons = [
        x[0] == np.concatenate([m.start_position, m.start_velocity]),
        x[n] == np.concatenate([m.final_position, m.final_velocity]),
        x[1:] == x[:-1] @ a_mat.T + (u + np.tile(g, (n, 1))) @ b_mat.T,
        cp.norm(u, 2, axis=1) <= sigma,
        sigma >= v.rho1,
        sigma <= v.rho2,
        u[:, 2] >= math.cos(v.tilt_max) * sigma,
        r >= np.tile(m.room_lower, (n + 1, 1)),
        r <= np.tile(m.room_upper, (n + 1, 1)),
        cp.abs(r[1:n] - ref[1:n]) <= radius,
    ]
    for node, normal, offset in zip(
        halfspaces.node, halfspaces.normal, halfspaces.offset, strict=True
    ):
        cons.append(normal @ r[node] >= offset)
    prob = cp.Problem(cp.Minimize(dt * cp.sum(sigma)), cons)
    prob.solve(solver=cp.CLARABEL)
    return prob, r.value


def test_first_scp_subproblem_matches_an_independent_cvxpy_formulation():
    m = load_mission("box_obstacle")
    s = ScpSettings()
    refs, _ = initial_guesses([m], [], 0.0, s.nudge)
    keep, sep = keepout_halfspaces(
        [m], refs, [], 0.0, (s.obstacle_margin_m, 0.0), RADIUS * 3**0.5
    )
    assert keep.size > 0 and sep.size == 0
    stack = StackedProgram([m])
    ours = solve_clarabel(stack.program(keep, sep, refs, RADIUS, s.slack_weight))
    assert stack.slack_sum(ours.z) <= 1e-7
    prob, r_ref = _oracle_subproblem(m, keep, refs[0].position, RADIUS)
    assert prob.status == "optimal"
    assert ours.objective == pytest.approx(prob.value, rel=TOL)
    r_ours = stack.split(ours.z)[0][0].position
    rows = np.sum(keep.normal * r_ours[keep.node], axis=1) - keep.offset
    assert np.min(rows) >= -TOL
    np.testing.assert_allclose(r_ours, r_ref, atol=1e-4)


BASE = textwrap.dedent(
    """
    [vehicle]
    mass = 0.019
    thrust_min = 0.028
    thrust_max = 0.279
    tilt_max_deg = 45.0
    [time]
    tf = 4.0
    steps = 40
    [room]
    lower = [-2.5, -2.5, 0.0]
    upper = [2.5, 2.5, 3.0]
    [start]
    position = [-1.5, 0.0, 1.0]
    velocity = [0.0, 0.0, 0.0]
    [final]
    position = [1.5, 0.0, 1.0]
    velocity = [0.0, 0.0, 0.0]
    """
)


@pytest.mark.parametrize(
    ("obstacle", "key", "expected"),
    [
        ('lo = [0, 0, 0]\nhi = [1, 1, 1]', "[[obstacles]][0].kind", "a value"),
        ('kind = "sphere"', "[[obstacles]][0].kind", '"box" or "cylinder"'),
        ('kind = "box"\nlo = [0, 0, 0]\nhi = [1, 0, 1]', "[[obstacles]][0].hi",
         "> lo"),
        ('kind = "box"\nlo = [0, 0]\nhi = [1, 1, 1]', "[[obstacles]][0].lo",
         "a list of 3 numbers"),
        ('kind = "box"\nlo = [0, 0, 0]\nhi = [1, 1, 1]\nradius = 1',
         "[[obstacles]][0].radius", "a known key of [[obstacles]][0]"),
        ('kind = "cylinder"\ncenter = [0, 0, 0]\nradius = 1\nz = [0, 1]',
         "[[obstacles]][0].center", "a list of 2 numbers"),
        ('kind = "cylinder"\ncenter = [0, 2]\nradius = -1\nz = [0, 1]',
         "[[obstacles]][0].radius", "a radius > 0 m"),
        ('kind = "cylinder"\ncenter = [0, 2]\nradius = 0.3\nz = [2, 1]',
         "[[obstacles]][0].z", "lo < hi"),
        ('kind = "cylinder"\ncenter = [0, 2]\nradius = 0.3', "[[obstacles]][0].z",
         "a value"),
        ('kind = "box"\nlo = [-2, -1, 0]\nhi = [-1, 1, 3]', "[start].position",
         "outside [[obstacles]][0] (box"),
    ],
)  # fmt: skip
def test_obstacle_errors_name_the_key(obstacle, key, expected):
    doc = tomllib.loads(BASE + "[[obstacles]]\n" + obstacle)
    with pytest.raises(MissionError) as info:
        mission_from_dict(doc)
    assert info.value.key == key
    assert expected in info.value.expected


def test_obstacles_need_a_fixed_tf():
    text = BASE.replace("tf = 4.0", 'tf = "min"')
    text += '[[obstacles]]\nkind = "box"\nlo = [0, 2, 0]\nhi = [1, 2.2, 1]\n'
    with pytest.raises(MissionError) as info:
        mission_from_dict(tomllib.loads(text))
    assert info.value.key == "[time].tf" and "fixed tf" in info.value.expected


def test_obstacles_must_be_an_array_of_tables():
    with pytest.raises(MissionError) as info:
        mission_from_dict(tomllib.loads("obstacles = 3\n" + BASE))
    assert info.value.key == "[[obstacles]]"


def test_signed_distances_are_exact():
    box = Box([0.0, 0.0, 0.0], [1.0, 2.0, 3.0])
    pts = np.array([[2.0, 1.0, 1.0], [2.0, 3.0, 4.0], [0.5, 1.0, 1.0], [0.1, 1, 1]])
    np.testing.assert_allclose(
        box.signed_distance(pts), [1.0, math.sqrt(3), -0.5, -0.1]
    )
    cyl = Cylinder([1.0, 1.0], 0.5, 0.0, 2.0)
    pts = np.array([[2.5, 1.0, 1.0], [2.5, 1.0, 3.0], [1.0, 1.0, 1.0], [1, 1, 1.9]])
    np.testing.assert_allclose(
        cyl.signed_distance(pts), [1.0, math.sqrt(2), -0.5, -0.1]
    )
    # support functions: max of n . x over the shape's corners / rim
    n = np.array([[0.6, 0.0, 0.8], [-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(box.support(n), [0.6 + 2.4, 0.0])
    np.testing.assert_allclose(cyl.support(n), [0.6 * 1.5 + 1.6, -0.5])


def test_cli_prints_scp_facts(capsys):
    assert main(["plan", "box_obstacle"]) == 0
    text = capsys.readouterr().out
    assert "SCP" in text and "converged" in text and "clearance" in text
    assert main(["plan", "box_obstacle", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scp_converged"] and out["worst_clearance_m"] >= 0
    assert len(out["lossless_gaps"]) == out["scp_iterations"]
