"""Cached structures, every SOCP backend against CVXPY, and solver trouble.

Missions are generated from seeds (numpy ``default_rng``) on both shipped
vehicle profiles, not only the shipped missions: random start and final
states, waypoints with free components, corridors with open sides, tilt
limits, grids and final times, some with a thrust-rate limit.
"""

import dataclasses

import numpy as np
import pytest
from cvxpy_oracle import residuals, solve_loop, solve_vectorised

import offboard
from offboard.mission.model import Corridor, Mission, TimeMode, VehicleLimits, Waypoint
from offboard.planning import convex, min_time
from offboard.planning.backends import BACKENDS, ClarabelSettings
from offboard.planning.backends.clarabel_ import solve_clarabel
from offboard.planning.backends.qoco_ import solve_qoco
from offboard.planning.formulation import Layout, build_program, socp_shape
from offboard.planning.parametric import PROGRAMS, ProgramCache
from offboard.planning.trouble import NumericalTrouble, column_scales, rescaled
from offboard.vehicle.file import load_vehicle

PROFILES = ("cf1-2014", "cf21")
SEEDS = range(6)
TOL = 1e-6
ROOM = (np.array([-2.5, -2.5, 0.0]), np.array([2.5, 2.5, 3.0]))
SOCP_BACKENDS = [name for name, b in BACKENDS.items() if b.socp]


def limits(profile: str, tilt_deg: float, jerk: float = np.inf) -> VehicleLimits:
    """The planner's limits of a shipped vehicle file."""
    v = load_vehicle(profile)
    return VehicleLimits(
        v.mass_kg, v.thrust_min_n, v.thrust_max_n, np.radians(tilt_deg), jerk
    )


def generated(seed: int, profile: str, jerk: bool = False) -> Mission:
    """A random indoor mission of ``profile`` (most feasible, some not)."""
    rng = np.random.default_rng(seed)
    tf = float(rng.uniform(2.5, 6.0))

    def point() -> np.ndarray:
        return np.array([*rng.uniform(-2.0, 2.0, 2), rng.uniform(0.5, 2.5)])

    waypoints = []
    for _ in range(int(rng.integers(0, 3))):
        wp = point()
        if rng.random() < 0.4:
            wp[int(rng.integers(0, 3))] = np.nan
        waypoints.append(Waypoint(float(rng.uniform(0.2, 0.8)) * tf, wp))
    corridors = []
    for _ in range(int(rng.integers(0, 3))):
        lo = float(rng.uniform(-2.5, -0.5))
        corridors.append(
            Corridor(
                float(rng.uniform(0.1, 0.4)) * tf,
                float(rng.uniform(0.5, 0.9)) * tf,
                np.array([lo, -np.inf, 0.3]),
                np.array([lo + float(rng.uniform(1.5, 4.0)), np.inf, np.inf]),
            )
        )
    return Mission(
        vehicle=limits(profile, float(rng.uniform(25, 60)), 12.0 if jerk else np.inf),
        tf=tf,
        steps=int(rng.integers(8, 60)),
        room_lower=ROOM[0],
        room_upper=ROOM[1],
        start_position=point(),
        start_velocity=rng.uniform(-0.8, 0.8, 3),
        final_position=point(),
        final_velocity=np.zeros(3),
        waypoints=tuple(waypoints),
        corridors=tuple(corridors),
        name=f"generated-{profile}-{seed}",
    )


def variants(m: Mission) -> list[Mission]:
    """Same shape, new data: as a tf search, a replan or a target would change it."""
    rng = np.random.default_rng(99)
    v = m.vehicle
    return [
        m.with_tf(0.8 * m.tf),
        m.with_tf(1.3 * m.tf),
        dataclasses.replace(
            m,
            start_position=m.start_position + rng.uniform(-0.2, 0.2, 3),
            start_velocity=rng.uniform(-0.5, 0.5, 3) + 0.1,
        ),
        dataclasses.replace(m, final_position=m.final_position + 0.1),
        dataclasses.replace(
            m, vehicle=dataclasses.replace(v, tilt_max=0.9 * v.tilt_max)
        ),
        dataclasses.replace(m, start_accel=np.array([0.3, -0.2, 9.9])),
    ]


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("jerk", [False, True])
def test_cached_program_is_the_fresh_build(profile, seed, jerk):
    """A workspace's program for new data equals `build_program` exactly."""
    cache = ProgramCache()
    m = generated(seed, profile, jerk)
    with cache.checkout(m) as (_, first):
        pass
    for other in variants(m):
        fresh = build_program(other)
        if socp_shape(other) != socp_shape(m):  # a node moved: a new structure
            continue
        with cache.checkout(other) as (ws, p):
            assert ws.uses > 1
            np.testing.assert_array_equal(p.A.indptr, fresh.A.indptr)
            np.testing.assert_array_equal(p.A.indices, fresh.A.indices)
            np.testing.assert_allclose(p.A.data, fresh.A.data, rtol=1e-15, atol=0)
            np.testing.assert_array_equal(p.b, fresh.b)
            np.testing.assert_array_equal(p.q, fresh.q)
            assert [s.name for s in p.spans] == [s.name for s in fresh.spans]
    assert cache.hits >= 3 and first.shape == build_program(m).shape


def test_a_new_shape_gets_a_new_structure():
    """Another grid, waypoint or excluded group is a different shape, not reused."""
    m = offboard.load_mission("table_4_2")
    cache = ProgramCache()
    shapes = [m, m.with_steps(m.steps + 1), dataclasses.replace(m, waypoints=())]
    for mm in shapes:
        with cache.checkout(mm):
            pass
    with cache.checkout(m, frozenset({"final"})) as (_, p):
        assert "final" not in {s.group for s in p.spans}
    assert cache.hits == 0 and cache.misses == 4


def check_oracle(m: Mission, p: offboard.Plan, ref) -> None:
    """Fuel within 1e-6 relative, every oracle residual and the loss gap <= 1e-6."""
    assert abs(p.fuel - ref.objective) <= TOL * abs(ref.objective)
    res = residuals(m, p.position, p.velocity, p.accel, p.sigma)
    assert max(res.values()) <= TOL, res
    assert p.lossless_gap <= TOL
    np.testing.assert_allclose(np.linalg.norm(p.accel, axis=1), p.sigma, atol=TOL)


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("seed", SEEDS)
def test_every_socp_backend_matches_cvxpy(profile, seed):
    """Generated missions, each backend through the cache: CVXPY's verdict and optimum.

    The mission is planned twice and then at a new tf by each backend, so
    the later solves are data updates of the kept solvers.
    """
    base = generated(seed, profile)
    for m in (base, base.with_tf(1.1 * base.tf)):
        ref = solve_vectorised(m)
        for backend in SOCP_BACKENDS:
            s = offboard.PlannerSettings(backend=backend)
            for _ in range(2 if m is base else 1):
                if ref.status == "infeasible":
                    with pytest.raises(offboard.InfeasibleMission):
                        offboard.plan(m, s, diagnose=False)
                    continue
                assert ref.status == "optimal"
                p = offboard.plan(m, s)
                assert p.stats.backend == backend
                check_oracle(m, p, ref)


@pytest.mark.parametrize("name", ["table_4_1", "table_4_2", "table_4_3"])
def test_shipped_missions_with_a_jerk_limit_match_the_loop_oracle(name):
    """Thrust-rate cones too (CVXPY's loop form has them), on each backend."""
    base = offboard.load_mission(name).with_steps(30)
    m = dataclasses.replace(
        base, vehicle=dataclasses.replace(base.vehicle, jerk_max=9.0)
    )
    ref = solve_loop(m)
    assert ref.status == "optimal"
    for backend in SOCP_BACKENDS:
        s = offboard.PlannerSettings(backend=backend)
        for _ in range(2):  # the second solve reuses the structure and solver
            check_oracle(m, offboard.plan(m, s), ref)


def test_kept_solvers_give_the_one_off_solution():
    """Solves through a workspace's kept solvers equal fresh one-off solves.

    A tight duality gap (1e-9), so that z itself is pinned down: at the
    planner's 1e-7 the fuel agrees to ~1e-8 but u may move by ~1e-5 along
    a nearly flat direction of the optimum.
    """
    m = offboard.load_mission("table_4_3")
    cache = ProgramCache()
    tight = ClarabelSettings(tol_gap=1e-9)
    for tf in (m.tf, 0.9 * m.tf, 1.2 * m.tf, m.tf):
        mm = m.with_tf(tf)
        with cache.checkout(mm) as (ws, p):
            kept = solve_clarabel(p, tight, ws.solvers)
            kept_q = solve_qoco(p, slots=ws.solvers)
        fresh = solve_clarabel(build_program(mm), tight)
        np.testing.assert_allclose(kept.z, fresh.z, atol=1e-7)
        assert kept_q.objective == pytest.approx(fresh.objective, rel=1e-7)
    assert cache.hits == 3


def test_qoco_answers_infeasible_missions_through_clarabel():
    """QOCO proves nothing: an infeasible program is decided by Clarabel."""
    m = offboard.load_mission("table_4_2").with_tf(0.8)  # below tf_min = 1.54 s
    with pytest.raises(offboard.InfeasibleMission):
        offboard.plan(m, offboard.PlannerSettings(backend="qoco"), diagnose=False)
    sol = solve_qoco(build_program(m))
    assert (
        sol.solver_status.startswith("qoco:QOCO_") and "clarabel:" in sol.solver_status
    )
    assert not sol.status.feasible


@pytest.mark.parametrize("mode", [TimeMode.MIN_TIME, TimeMode.MIN_FUEL])
@pytest.mark.parametrize("backend", ["clarabel", "qoco"])
def test_searches_reuse_the_structure_and_find_the_same_tf(mode, backend):
    """A tf search through the cache picks the tf of one built afresh every time."""
    m = dataclasses.replace(offboard.load_mission("table_4_2"), time_mode=mode)
    fresh = dataclasses.replace(BACKENDS["clarabel"], reuses=False)
    s = offboard.PlannerSettings()
    probe = lambda mm: convex._solve(mm, s, fresh)  # noqa: E731
    search = min_time.min_time if mode is TimeMode.MIN_TIME else min_time.min_fuel
    args = (probe,) if mode is TimeMode.MIN_TIME else (probe, convex._fuel)
    expected = search(m, *args, s.tf_tolerance)
    hits = PROGRAMS.hits
    p = offboard.plan(m, offboard.PlannerSettings(backend=backend))
    assert PROGRAMS.hits - hits >= p.stats.solves - 1
    assert p.tf == pytest.approx(expected.tf, rel=1e-9)
    assert p.stats.solves == expected.solves


@pytest.mark.parametrize("name", ["table_4_1", "table_4_2", "table_4_3"])
def test_rescaled_program_has_the_same_optimum(name):
    """Unit-order variables and rows: the same optimum, ``z = D z'`` feasible.

    (The minimiser need not be unique: positions inside a corridor can
    move at no cost, so the optimum value and feasibility are compared.)
    """
    m = offboard.load_mission(name)
    p = build_program(m)
    d = column_scales(m, Layout(m.steps), p.shape[1])
    scaled, _, c = rescaled(p, d)
    assert np.abs(scaled.A.data).max() <= 1 + 1e-12
    a, b = solve_clarabel(p), solve_clarabel(scaled)
    assert b.objective / c == pytest.approx(a.objective, rel=1e-7)
    assert max(p.residuals(b.z * d).values()) <= 1e-6


def test_solver_trouble_is_retried_then_named():
    """A solver stop is retried rescaled, then raised naming the conditioning."""
    m = offboard.load_mission("table_4_1")
    s = offboard.PlannerSettings(clarabel=ClarabelSettings(max_iter=3))
    with pytest.raises(NumericalTrouble) as err:
        offboard.plan(m, s)
    e = err.value
    assert isinstance(e, offboard.SolverFailed)  # the CLI's exit 3
    assert e.statuses == ("MaxIterations", "MaxIterations")
    text = str(e)
    assert "numerical trouble" in text and m.name in text and "rescaled" in text
    assert "coefficients span" in text and "dt = " in text and "lengths up to" in text
    assert e.conditioning.length_m == pytest.approx(60.0)  # the room: x <= 60 m
