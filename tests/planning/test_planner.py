"""The planner against an independent CVXPY formulation and closed forms."""

import dataclasses

import numpy as np
import pytest
import scipy.linalg
from cvxpy_oracle import residuals, solve_loop, solve_vectorised
from generated_missions import PROFILES, generated
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import offboard
from offboard.mission.model import Corridor, Mission, TimeMode, VehicleLimits, Waypoint
from offboard.model import zoh_matrices
from offboard.planning.formulation import build_program
from offboard.planning.min_time import tf_lower_bound

SHIPPED = ["table_4_1", "table_4_2", "table_4_3"]
TOL = 1e-6


def check_against_oracle(m: Mission, p: offboard.Plan) -> None:
    """Objective within 1e-6 relative; every oracle residual <= 1e-6."""
    ref = solve_vectorised(m)
    assert ref.status == "optimal"
    assert abs(p.fuel - ref.objective) <= TOL * abs(ref.objective)
    res = residuals(m, p.position, p.velocity, p.accel, p.sigma)
    assert max(res.values()) <= TOL, res
    assert p.lossless_gap <= TOL


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("steps", [25, 50, 200])
def test_shipped_missions_match_cvxpy(name, steps):
    """Each thesis mission: same optimum as CVXPY, feasible, lossless."""
    m = offboard.load_mission(name).with_steps(steps)
    p = offboard.plan(m)
    assert p.status == "optimal"
    assert p.position.shape == (steps + 1, 3) and p.accel.shape == (steps, 3)
    check_against_oracle(m, p)


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("backend", ["clarabel", "qpsolvers"])
def test_thrust_rate_limit_matches_cvxpy_and_holds(name, backend):
    """A jerk limit: the SOCP equals CVXPY's full-state loop; both backends obey it.

    The limit binds (the unlimited plan steps its thrust vector by far more
    than ``jerk_max dt``), the plan joins hover at its ends at rest, and
    the fuel-optimal plan stays lossless.
    """
    base = offboard.load_mission(name)
    jerk = 7.0
    m = dataclasses.replace(
        base, vehicle=dataclasses.replace(base.vehicle, jerk_max=jerk)
    )
    p = offboard.plan(m, offboard.PlannerSettings(backend=backend))
    steps = np.linalg.norm(np.diff(p.accel, axis=0), axis=1)
    free = offboard.plan(base)
    assert np.linalg.norm(np.diff(free.accel, axis=0), axis=1).max() > 2 * jerk * m.dt
    assert steps.max() <= jerk * m.dt * (1 + 1e-6)
    for u_end in (p.accel[0], p.accel[-1]):
        assert np.linalg.norm(u_end + m.gravity) <= jerk * m.dt * (1 + 1e-6)
    if backend == "clarabel":
        ref = solve_loop(m)
        assert ref.status == "optimal"
        assert abs(p.fuel - ref.objective) <= TOL * abs(ref.objective)
        res = residuals(m, p.position, p.velocity, p.accel, p.sigma)
        assert max(res.values()) <= TOL, res
        assert p.lossless_gap <= TOL


def test_thesis_defect_b_has_dt():
    """The exact ZOH (expm) has B = [dt^2/2 I; dt I], not the thesis' [.; I]."""
    dt = 0.08
    cont = np.zeros((9, 9))
    cont[0:3, 3:6] = np.eye(3)
    cont[3:6, 6:9] = np.eye(3)
    exact = scipy.linalg.expm(cont * dt)
    A, B = zoh_matrices(dt)
    np.testing.assert_allclose(exact[:6, :6], A, atol=1e-15)
    np.testing.assert_allclose(exact[:6, 6:], B, atol=1e-15)


def test_plan_is_the_zoh_simulation_of_its_input():
    """Forward-simulating u with the exact ZOH reproduces the plan's states."""
    m = offboard.load_mission("table_4_2")
    p = offboard.plan(m)
    A, B = zoh_matrices(p.dt)
    x = np.concatenate([m.start_position, m.start_velocity])
    for k in range(p.steps):
        x = A @ x + B @ (p.accel[k] + m.gravity)
        np.testing.assert_allclose(x[:3], p.position[k + 1], atol=1e-6)
        np.testing.assert_allclose(x[3:], p.velocity[k + 1], atol=1e-6)
    pos, vel, _ = p.sample(p.t)
    np.testing.assert_allclose(pos, p.position, atol=1e-9)
    np.testing.assert_allclose(vel, p.velocity, atol=1e-9)


def test_hover_has_zero_residuals_without_a_solver():
    """A hand-built hover trajectory satisfies every block of the program."""
    m = offboard.load_mission("table_4_2")
    m = dataclasses.replace(
        m, final_position=m.start_position, waypoints=(), corridors=()
    )
    n = m.steps
    r = np.tile(m.start_position, n + 1)
    u = np.tile(-m.gravity, n)
    sigma = np.full(n, np.linalg.norm(m.gravity))
    program = build_program(m)
    res = program.residuals(np.concatenate([r, u, sigma]))
    assert set(res) >= {"dynamics", "start", "final", "lcvx_norm", "pointing", "room"}
    assert max(res.values()) < 1e-12
    # and a wrong input shows up in the dynamics block by name
    res = program.residuals(np.concatenate([r, 0.9 * u, sigma]))
    assert res["dynamics"] > 1e-3


def test_intersample_check_matches_dense_sampling():
    """The closed-form between-node check equals brute-force sampling."""
    m = offboard.load_mission("table_4_2").with_steps(25)
    p = offboard.plan(m)
    pos, _, _ = p.sample(np.linspace(0, p.tf, 200_001))
    dense = max(
        float(np.max(pos[:, 2] - m.room_upper[2])),
        float(np.max(m.room_lower - pos)),
        float(np.max(pos - m.room_upper)),
        0.0,
    )
    assert p.intersample.block == "room"
    assert p.intersample.violation == pytest.approx(dense, abs=1e-9)
    assert p.intersample.violation > 0  # the fuel optimum coasts up to the ceiling


def _dense_violation(p, lower, upper, start, end) -> float:
    """Worst box violation of ``p`` sampled every 0.2 ms over [start, end], m."""
    t = np.union1d(np.linspace(start, end, int((end - start) / 2e-4) + 2), [start, end])
    pos, _, _ = p.sample(t)
    excess = np.maximum(pos - upper, lower - pos)
    return max(0.0, float(np.max(np.where(np.isfinite(excess), excess, -np.inf))))


@pytest.mark.parametrize("profile", PROFILES)
def test_intersample_check_matches_dense_sampling_on_generated_missions(profile):
    """Room and every corridor (partial windows, free sides) against sampling.

    The check solves exactly only the intervals whose nodes come within
    ``|a| h^2 / 8`` of a bound; sampling every interval finds the same worst
    violations, also where the check leaves intervals out.
    """
    violated = 0
    for seed in range(12):
        m = generated(seed, profile)
        try:
            p = offboard.plan(m)
        except offboard.InfeasibleMission:
            continue
        boxes = {"room": (m.room_lower, m.room_upper, 0.0, m.tf)}
        for j, c in enumerate(m.corridors):
            boxes[f"corridor[{j}]"] = (c.lower, c.upper, c.start, c.end)
        for name, (lower, upper, start, end) in boxes.items():
            dense = _dense_violation(p, lower, upper, start, end)
            got = p.intersample.by_block[name]
            assert dense - 1e-9 <= got <= dense + 1e-6, (seed, name, got, dense)
            violated += got > 1e-6
    assert violated >= 2  # the sampled bound is exercised, not only zeros


def test_table_4_3_corridors_route_around_the_pillar():
    """The corridor plan stays off the pillar x, y in [-0.5, 0.5] at all times."""
    p = offboard.plan(offboard.load_mission("table_4_3"))
    pos, _, _ = p.sample(np.linspace(0, p.tf, 20_001))
    inside = np.all(np.abs(pos[:, :2]) <= 0.5, axis=1)
    assert not np.any(inside)
    assert p.intersample.by_block["corridor[0]"] < 1e-6
    assert p.intersample.by_block["corridor[1]"] < 1e-6


def test_min_time_is_within_one_percent_of_the_boundary():
    """The tf found is feasible and tf / 1.01 is infeasible (by the CVXPY oracle)."""
    base = offboard.load_mission("table_4_2")
    m = dataclasses.replace(base, time_mode=TimeMode.MIN_TIME)
    p = offboard.plan(m)
    assert solve_vectorised(base.with_tf(p.tf)).status == "optimal"
    assert solve_vectorised(base.with_tf(p.tf / 1.01)).status == "infeasible"
    check_against_oracle(base.with_tf(p.tf), p)
    assert p.stats.solves <= 12


def test_min_time_lower_bound_is_below_the_minimum():
    """The physical lower bound never exceeds the minimum feasible tf."""
    for name in SHIPPED:
        base = offboard.load_mission(name)
        p = offboard.plan(dataclasses.replace(base, time_mode=TimeMode.MIN_TIME))
        bound = tf_lower_bound(base)
        assert 0 < bound <= p.tf / 1.01


def test_min_fuel_is_a_local_minimum():
    """Golden section: fuel at tf* is no worse than nearby tfs or tf_min.

    Below tf* the nearby tf is half-way down to the minimum feasible tf (tf*
    of Table 4.2 is within 3 % of it), so every comparison is with a plan.
    """
    base = offboard.load_mission("table_4_2")
    p = offboard.plan(dataclasses.replace(base, time_mode=TimeMode.MIN_FUEL))
    tmin = offboard.plan(dataclasses.replace(base, time_mode=TimeMode.MIN_TIME))
    assert p.fuel <= tmin.fuel
    assert p.tf >= tmin.tf
    fixed = dataclasses.replace(base, time_mode=TimeMode.FIXED)
    for tf in ((tmin.tf + p.tf) / 2, 1.03 * p.tf, 1.2 * p.tf):
        other = solve_vectorised(fixed.with_tf(tf))
        assert other.status == "optimal", tf
        assert p.fuel <= other.objective * (1 + 1e-3), tf


ROOM = (np.array([-2.5, -2.5, 0.0]), np.array([2.5, 2.5, 3.0]))
coord = st.floats(-2.0, 2.0)
point = st.tuples(coord, coord, st.floats(0.5, 2.5)).map(np.array)


@st.composite
def missions(draw) -> Mission:
    """Random indoor missions; most feasible, some not."""
    tf = draw(st.floats(2.5, 6.0))
    waypoints, corridors = [], []
    if draw(st.booleans()):
        wp = draw(point)
        if draw(st.booleans()):
            wp[2] = np.nan
        waypoints.append(Waypoint(draw(st.floats(0.2, 0.8)) * tf, wp))
    if draw(st.booleans()):
        lo = draw(st.floats(-2.5, -0.5))
        corridors.append(
            Corridor(
                draw(st.floats(0.2, 0.4)) * tf,
                draw(st.floats(0.5, 0.8)) * tf,
                np.array([lo, -np.inf, 0.3]),
                np.array([lo + draw(st.floats(1.0, 4.0)), np.inf, np.inf]),
            )
        )
    return Mission(
        vehicle=VehicleLimits(
            0.019, 0.028, draw(st.floats(0.2, 0.4)), np.radians(draw(st.floats(20, 60)))
        ),
        tf=tf,
        steps=draw(st.integers(8, 40)),
        room_lower=ROOM[0],
        room_upper=ROOM[1],
        start_position=draw(point),
        start_velocity=draw(st.tuples(*[st.floats(-1, 1)] * 3).map(np.array)),
        final_position=draw(point),
        final_velocity=np.zeros(3),
        waypoints=tuple(waypoints),
        corridors=tuple(corridors),
        name="random",
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(missions())
def test_random_missions_match_cvxpy(m):
    """Random missions: same feasibility verdict and same optimum as CVXPY."""
    ref = solve_vectorised(m)
    if ref.status == "infeasible":
        with pytest.raises(offboard.InfeasibleMission):
            offboard.plan(m)
        return
    check_against_oracle(m, offboard.plan(m))
