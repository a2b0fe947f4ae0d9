"""Joint swarm planning: separation in continuous time, both methods, files."""

import itertools
import json
import textwrap
import tomllib

import numpy as np
import pytest

from offboard.cli.main import main
from offboard.mission.model import MissionError
from offboard.mission.swarm_file import is_swarm_file, load_swarm, swarm_from_dict
from offboard.planning import plan
from offboard.planning.nonconvex.keepout import Trajectory, pair_distance
from offboard.planning.nonconvex.scp import ScpSettings
from offboard.planning.nonconvex.swarm import plan_swarm

TOL = 1e-6


@pytest.fixture(scope="module")
def swap4():
    return load_swarm("swap4")


@pytest.fixture(scope="module", params=["stacked", "prioritized"])
def swarm_plan(request, swap4):
    return plan_swarm(swap4, method=request.param)


def dense_separation(plans, per_interval: int = 200) -> float:
    """Smallest pairwise distance of the continuous plans, sampled densely."""
    p0 = plans[0]
    t = np.linspace(0.0, p0.tf, p0.steps * per_interval + 1)
    pos = [p.sample(t)[0] for p in plans]
    return min(
        float(np.min(np.linalg.norm(a - b, axis=1)))
        for a, b in itertools.combinations(pos, 2)
    )


def test_swap4_keeps_the_separation_in_continuous_time(swarm_plan, swap4):
    sp = swarm_plan
    assert sp.converged
    assert sp.min_separation_m >= swap4.min_separation_m
    assert dense_separation(sp.plans) >= swap4.min_separation_m
    assert sp.min_separation_m <= dense_separation(sp.plans) + 1e-9  # exact <= any


def test_swap4_plans_are_lossless_and_meet_their_boundary_conditions(swarm_plan, swap4):
    t0 = swarm_plan.plans[0].t
    for m, p in zip(swap4.missions, swarm_plan.plans, strict=True):
        np.testing.assert_array_equal(p.t, t0)  # one clock
        assert p.lossless_gap <= TOL and max(p.stats.lossless_gaps) <= TOL
        np.testing.assert_allclose(p.position[0], m.start_position, atol=TOL)
        np.testing.assert_allclose(p.position[-1], m.final_position, atol=TOL)
        np.testing.assert_allclose(p.velocity[0], m.start_velocity, atol=TOL)
        np.testing.assert_allclose(p.velocity[-1], m.final_velocity, atol=1e-5)
        # the room holds at the nodes (as in every plan); between them, mm
        assert p.intersample.violation <= 0.005


def test_stacked_fuel_is_no_more_than_prioritized(swap4):
    s = ScpSettings()
    stacked = plan_swarm(swap4, method="stacked", scp=s)
    prioritized = plan_swarm(swap4, method="prioritized", scp=s)
    # both are local optima of a non-convex problem (stacked from the
    # roundabout guess, prioritized one vehicle at a time): stacked is no
    # worse than prioritized to 0.01 %, not a theorem to the last digit
    assert stacked.fuel <= prioritized.fuel * (1 + 1e-4)
    free = sum(plan(m).fuel for m in swap4.missions)
    assert stacked.fuel > free  # the separation costs fuel


def test_exact_pair_distance_matches_dense_sampling():
    rng = np.random.default_rng(3)
    n, dt = 10, 0.2
    trajs = []
    for _ in range(2):
        u = rng.normal(0, 3, (n, 3)) + [0, 0, 9.81]
        v = np.zeros((n + 1, 3))
        r = np.zeros((n + 1, 3))
        r[0] = rng.normal(0, 0.5, 3)
        a = u + [0, 0, -9.81]
        for k in range(n):
            r[k + 1] = r[k] + dt * v[k] + dt * dt / 2 * a[k]
            v[k + 1] = v[k] + dt * a[k]
        trajs.append(Trajectory(r, v, u))
    exact, when = pair_distance(trajs[0], trajs[1], dt)
    tau = np.linspace(0, dt, 2001)[None, :, None]
    rel = []
    for t in trajs:
        a = (t.accel + [0, 0, -9.81])[:, None]
        rel.append(t.position[:-1, None] + t.velocity[:-1, None] * tau + a / 2 * tau**2)
    dense = float(np.min(np.linalg.norm(rel[0] - rel[1], axis=2)))
    assert exact <= dense + 1e-12 and dense - exact <= 1e-6
    assert 0 <= when <= n * dt


def test_shipped_swap4_file(swap4):
    assert is_swarm_file("swap4") and not is_swarm_file("table_4_2")
    assert swap4.size == 4 and swap4.vehicle_names == ("cf1", "cf2", "cf3", "cf4")
    assert 0.4 <= swap4.min_separation_m <= 0.5
    for m in swap4.missions:
        assert m.start_position[2] == 1.0 and m.room_lower[2] >= 0.5
        assert (m.tf, m.steps) == (swap4.missions[0].tf, swap4.missions[0].steps)


BASE = textwrap.dedent(
    """
    name = "two"
    min_separation = 0.4
    [vehicle]
    mass = 0.019
    thrust_min = 0.028
    thrust_max = 0.279
    tilt_max_deg = 45.0
    [time]
    tf = 4.0
    steps = 20
    [room]
    lower = [-2.5, -2.5, 0.5]
    upper = [2.5, 2.5, 2.0]
    """
)
ONE = '[[vehicles]]\nname = "a"\nstart = [-1, 0, 1]\nfinal = [1, 0, 1]\n'
TWO = '[[vehicles]]\nname = "b"\nstart = [1, 0, 1]\nfinal = [-1, 0, 1]\n'


@pytest.mark.parametrize(
    ("text", "key", "expected"),
    [
        (BASE.replace("min_separation = 0.4", "") + ONE, "min_separation", "> 0"),
        (BASE.replace("0.4", "-1") + ONE, "min_separation", "a distance > 0 m"),
        (BASE, "[[vehicles]]", "a non-empty array"),
        (BASE + ONE + TWO.replace('"b"', '"a"'), "[[vehicles]][1].name", "unique"),
        (BASE + ONE + TWO.replace("[1, 0, 1]", "[-0.8, 0, 1]", 1),
         "[[vehicles]][1].start", "at least min_separation = 0.4 m"),
        (BASE + ONE + TWO.replace("[1, 0, 1]", "[9, 0, 1]", 1),
         "[[vehicles]][1].start", "inside the room"),
        (BASE + ONE + TWO + "colour = 1\n", "[[vehicles]][1].colour", "a known key"),
        (BASE + ONE.replace("final", "goal"), "[[vehicles]][0].goal", "a known key"),
        (BASE + ONE + TWO + "[[vehicles.waypoints]]\ntime = 9.0\n"
         "position = [0, 1, 1]\n", "[[vehicles]][1].waypoints[0].time", "[0, tf"),
        (BASE + '[[obstacles]]\nkind = "box"\nlo = [-2, -1, 0]\nhi = [-0.5, 1, 3]\n'
         + ONE, "[[vehicles]][0].start", "outside [[obstacles]][0]"),
        ("wind = 3\n" + BASE + ONE, "wind", "a known key"),
    ],
)  # fmt: skip
def test_swarm_file_errors_name_the_key(text, key, expected):
    with pytest.raises(MissionError) as info:
        swarm_from_dict(tomllib.loads(text))
    assert info.value.key == key, str(info.value)
    assert expected in info.value.expected


def test_two_vehicles_with_an_obstacle_swap_around_it():
    text = BASE + '[[obstacles]]\nkind = "cylinder"\ncenter = [0, 1.2]\n'
    text += "radius = 0.3\nz = [0, 3]\n" + ONE + TWO
    swarm = swarm_from_dict(tomllib.loads(text))
    sp = plan_swarm(swarm)
    assert sp.converged and sp.min_separation_m >= 0.4
    assert dense_separation(sp.plans) >= 0.4
    assert sp.worst_clearance_m >= 0.0
    cyl = swarm.missions[0].obstacles[0]
    for p in sp.plans:
        t = np.linspace(0, p.tf, 4001)
        assert np.min(cyl.signed_distance(p.sample(t)[0])) >= 0.0


def test_cli_plans_a_swarm_file_as_json(capsys):
    assert main(["plan", "swap4", "--json", "--method", "prioritized"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "prioritized" and len(out["vehicles"]) == 4
    assert out["min_separation_m"] >= out["required_separation_m"] == 0.45
    assert all(v["lossless_gap"] <= TOL for v in out["vehicles"])
