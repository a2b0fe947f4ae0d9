"""Cached structures, every SOCP backend against CVXPY, screening, solver trouble.

Missions are generated from seeds (numpy ``default_rng``) on both shipped
vehicle profiles, not only the shipped missions: random start and final
states, waypoints with free components, corridors with open sides, tilt
limits, grids and final times, some with a thrust-rate limit.

Screened solves (the default) leave room and corridor rows out and check
them on the answer: they must give the optimum of the full program, the
same fuel as solving every row (``screen=False``), every row of the full
program satisfied, also when a row left out turns out to be needed (a
miss: the full program is solved) and when the mission is infeasible (a
certificate of the full program).
"""

import dataclasses

import numpy as np
import pytest
from cvxpy_oracle import residuals, solve_loop, solve_vectorised
from generated_missions import PROFILES, generated, limits

import offboard
from offboard.mission.model import Mission, TimeMode
from offboard.planning import convex, min_time
from offboard.planning.backends import BACKENDS, ClarabelSettings
from offboard.planning.backends.clarabel_ import solve_clarabel
from offboard.planning.backends.qoco_ import solve_qoco
from offboard.planning.formulation import Layout, build_program, socp_shape
from offboard.planning.solution import SolveStatus
from offboard.planning.solve.parametric import PROGRAMS, ProgramCache, new_workspace
from offboard.planning.solve.screening import Screen
from offboard.planning.solve.trouble import NumericalTrouble, column_scales, rescaled

SEEDS = range(6)
TOL = 1e-6
SOCP_BACKENDS = [name for name, b in BACKENDS.items() if b.socp]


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


def test_qoco_answers_itself_on_its_new_solvers_at_n_200():
    """Table 4.2 at N = 200: every plan QOCO's own answer, also on a new solver.

    The first plan sets up the full structure's solver, the second the
    screened structure's; QOCO 0.3.2 stalled on that first call (50
    iterations) and solved on the next: without the second call the plan
    came from Clarabel ("qoco:QOCO_MAX_ITER -> clarabel:Solved").
    """
    PROGRAMS.clear()
    m = offboard.load_mission("table_4_2").with_steps(200)
    s = offboard.PlannerSettings(backend="qoco")
    ref = offboard.plan(m, FULL)
    for _ in range(3):
        p = offboard.plan(m, s)
        assert p.stats.solver_status == "QOCO_SOLVED"
        assert p.fuel == pytest.approx(ref.fuel, rel=TOL)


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


# Screened solves (`offboard.planning.solve.screening`)

FULL = offboard.PlannerSettings(screen=False)


def plan_z(p: offboard.Plan) -> np.ndarray:
    """The plan as the SOCP's decision vector [r, u, sigma]."""
    return np.concatenate([p.position.ravel(), p.accel.ravel(), p.sigma])


def assert_optimum_of_full_program(m, screened, full) -> None:
    """Same fuel as every row solved, every row of ``m``'s program held."""
    assert screened.fuel == pytest.approx(full.fuel, rel=TOL)
    worst = build_program(m).residuals(plan_z(screened))
    assert max(worst.values()) <= TOL, worst
    assert screened.lossless_gap <= TOL


def workspace_of(m):
    """The cached workspace of ``m``'s shape (it is back in the cache)."""
    return PROGRAMS._free[socp_shape(m)][-1]


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("jerk", [False, True])
def test_screened_plans_are_the_full_programs_optimum(profile, seed, jerk):
    """Seeded missions and their same-shape variants, screened and not."""
    PROGRAMS.clear()
    m = generated(seed, profile, jerk)
    for mm in [m, m] + variants(m):  # the second and later solves are screened
        try:
            full = offboard.plan(mm, FULL, diagnose=False)
        except offboard.InfeasibleMission:
            with pytest.raises(offboard.InfeasibleMission):
                offboard.plan(mm, diagnose=False)
            continue
        assert_optimum_of_full_program(mm, offboard.plan(mm, diagnose=False), full)


@pytest.mark.parametrize("name", ["table_4_1", "table_4_2", "table_4_3"])
def test_shipped_missions_leave_rows_out_and_match(name):
    """A repeated plan leaves most box rows out and still finds the optimum."""
    PROGRAMS.clear()
    m = offboard.load_mission(name).with_steps(50)
    full = offboard.plan(m, FULL)
    offboard.plan(m)
    screened = offboard.plan(m)
    screen = workspace_of(m).screen
    assert screen.keep is not None and screen.keep.sum() < 0.5 * screen.rows.size
    assert screen.misses == 0
    assert_optimum_of_full_program(m, screened, full)


def pointing_kept(m) -> np.ndarray:
    """Which pointing rows the screen of ``m``'s shape keeps."""
    screen = workspace_of(m).screen
    return screen.keep[screen.col < 0]


@pytest.mark.parametrize("profile", PROFILES)
def test_tilt_rows_are_left_out_until_the_tilt_limit_binds(profile):
    """Table 4.2 never reaches its tilt limit: its pointing rows are left out.

    With the limit lowered until the plan rides it, the rows that bind are
    kept (or found missing and added) and the optimum is the full program's.
    """
    PROGRAMS.clear()
    m = dataclasses.replace(
        offboard.load_mission("table_4_2").with_steps(40), vehicle=limits(profile, 45)
    )
    offboard.plan(m)
    offboard.plan(m)
    assert not np.any(pointing_kept(m))
    tilts = []
    for tilt in (20.0, 10.0):  # the plan tilts 10.6 deg with a limit of 20
        low = dataclasses.replace(m, vehicle=limits(profile, tilt))
        full = offboard.plan(low, FULL)
        screened = offboard.plan(low)
        assert_optimum_of_full_program(low, screened, full)
        a = screened.accel
        tilts.append(np.arccos(a[:, 2] / np.linalg.norm(a, axis=1)).max())
    assert np.degrees(tilts[-1]) == pytest.approx(10.0, abs=0.05)  # it binds
    assert np.any(pointing_kept(m))


def test_a_needed_row_left_out_is_caught_and_the_full_program_solved():
    """A wall moved in after plans far from it: a miss, then the optimum."""
    PROGRAMS.clear()
    m = offboard.load_mission("table_4_2").with_steps(40)
    first = offboard.plan(m)
    offboard.plan(m)
    fixed = np.array([m.start_position, m.final_position, m.waypoints[0].position])
    # the side of the room the plan overshoots the ends and waypoint most by
    over = np.concatenate([first.position.max(axis=0) - fixed.max(axis=0),
                           fixed.min(axis=0) - first.position.min(axis=0)])  # fmt: skip
    side = int(np.argmax(over))  # 0..2: an upper bound, 3..5: a lower one
    assert over[side] > 0.05
    axis, upper = side % 3, side < 3
    bounds = [m.room_lower.copy(), m.room_upper.copy()]
    r = first.position[:, axis]
    # halfway between the plan's extreme and the fixed points': cuts it off
    if upper:
        bounds[1][axis] = r.max() - 0.5 * over[side]
    else:
        bounds[0][axis] = r.min() + 0.5 * over[side]
    moved = dataclasses.replace(m, room_lower=bounds[0], room_upper=bounds[1])
    assert socp_shape(moved) == socp_shape(m)
    screened = offboard.plan(moved)
    assert workspace_of(moved).screen.misses == 1
    assert np.all(screened.position <= bounds[1] + TOL)
    assert np.all(screened.position >= bounds[0] - TOL)
    assert_optimum_of_full_program(moved, screened, offboard.plan(moved, FULL))


def test_infeasible_rows_left_out_still_prove_infeasibility():
    """Contradictory bounds on rows left out: the screen finds them infeasible."""
    m = offboard.load_mission("table_4_2").with_steps(30)
    ws = new_workspace(m)
    p = ws.program
    screen = Screen.of(p, Layout(m.steps).u0)

    def solve(q, slots):
        return solve_clarabel(q, slots=slots)

    assert screen.solve(p, {}, solve).status.feasible  # learns the rows to keep
    left = ~screen.keep
    upper = {
        c: r
        for c, r, s in zip(
            screen.col[left], screen.rows[left], screen.sign[left], strict=True
        )
        if s > 0
    }
    lower = {
        c: r
        for c, r, s in zip(
            screen.col[left], screen.rows[left], screen.sign[left], strict=True
        )
        if s < 0
    }
    col = sorted(set(upper) & set(lower))[0]  # both bounds of one r left out
    b = p.b.copy()
    b[upper[col]], b[lower[col]] = 0.5, -0.7  # r <= 0.5 and r >= 0.7
    bad = dataclasses.replace(p, b=b)
    sol = screen.solve(bad, {}, solve)
    assert sol.status is SolveStatus.INFEASIBLE


def test_an_infeasible_screened_program_certifies_the_full_one():
    """Too short a tf after a feasible plan: the padded dual is a certificate."""
    PROGRAMS.clear()
    m = offboard.load_mission("table_4_2").with_steps(30)
    offboard.plan(m)
    short = m.with_tf(1.0)
    with PROGRAMS.checkout(short) as (ws, p):
        assert ws.screen.reduced is not None and not ws.screen.reduced.keep_row.all()
        sol = ws.screen.solve(p, ws.solvers, lambda q, s: solve_clarabel(q, slots=s))
    assert sol.status is SolveStatus.INFEASIBLE
    y = sol.dual
    assert y.shape == (p.shape[0],)
    assert float(p.b @ y) < 0
    scale = float(np.abs(y).max())
    assert np.abs(p.A.T @ y).max() <= 1e-6 * scale
    nonneg = slice(p.n_zero, p.n_zero + p.n_nonneg)
    assert y[nonneg].min() >= -1e-9 * scale


def test_with_tf_keeps_a_valid_mission_valid():
    """The fast `Mission.with_tf` gives what full validation accepts."""
    from offboard.mission.model import validate

    for seed in range(6):
        m = generated(seed, "cf21")
        for tf in (0.3 * m.tf, 1.7 * m.tf, 50.0):
            mm = m.with_tf(tf)
            validate(mm)
            full = dataclasses.replace(mm)  # through __post_init__
            assert [w.time for w in full.waypoints] == [w.time for w in mm.waypoints]
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(offboard.MissionError, match=r"\[time\]\.tf"):
            m.with_tf(bad)
