"""Partial condensing: the same optimum, exact recovery, certificates, tf-free ``A``.

The condensed program (`offboard.planning.solve.condensing`) is checked against
the program it came from, solved as it is by a fresh Clarabel solver, on
seeded generated missions of both profiles (`test_parametric.generated`):
the same fuel, every row of the full program satisfied by the recovered
``z``, the recovered duals stationary for the full program (``q + A'y = 0``)
and an infeasibility certificate of the condensed program one of the full
program (``A'y = 0``, ``b'y < 0``).
"""

import dataclasses

import numpy as np
import pytest
from generated_missions import PROFILES, generated

import offboard
from offboard.mission.model import Waypoint
from offboard.planning.backends.clarabel_ import ClarabelSettings, solve_clarabel
from offboard.planning.errors import SolverFailed
from offboard.planning.formulation import build_program, condensing_elimination
from offboard.planning.solution import SolveStatus
from offboard.planning.solve import condensing
from offboard.planning.solve.condensing import build, choose, condensed_solve
from offboard.planning.solve.parametric import PROGRAMS
from offboard.planning.solve.screening import Screen, _reduce

SEEDS = range(6)
TIGHT = ClarabelSettings(tol=1e-9, tol_gap=1e-9)
"""Tighter than the planner's 1e-8, so two formulations' optima agree to ~1e-8."""


def h_of(m: offboard.Mission) -> float:
    """``dt^2/2`` of ``m``, s^2."""
    return 0.5 * m.dt * m.dt


def screened(m: offboard.Mission):
    """``m``'s program without the room rows farther than 0.1 of the extent."""
    p = build_program(m)
    sol = solve_clarabel(p, TIGHT)
    screen = Screen.of(p, 3 * (m.steps + 1))
    keep_row = np.ones(p.shape[0], bool)
    near = screen.slack(p, sol.z) <= screen._threshold(p, sol.z)
    keep_row[screen.rows[~near]] = False
    return p, _reduce(p, keep_row).program(p), sol


def feasible_missions():
    """Seeded generated missions (both profiles) that have a plan, N >= 20."""
    out = []
    for profile in PROFILES:
        for seed in SEEDS:
            m = generated(seed, profile)
            m = m.with_steps(max(m.steps, 20))
            if solve_clarabel(build_program(m)).status.feasible:
                out.append(m)
    return out


MISSIONS = feasible_missions()


@pytest.mark.parametrize("m", MISSIONS, ids=lambda m: m.name)
@pytest.mark.parametrize("block", [8, condensing.BLOCK_NODES])
def test_condensed_optimum_is_the_full_programs(m, block):
    """Fuel to 1e-7, the full rows satisfied, duals stationary on every column.

    1e-7: two solves of one program by Clarabel at 1e-9 differ by ~1e-8
    relative here; the planner's own bound against CVXPY is 1e-6.
    """
    _, q, ref = screened(m)
    el = condensing_elimination(q, block)
    c = build(q, el, h_of(m))
    assert condensing._estimated_size(q, el) >= c.size  # the bound before a build
    x = c.scaled(q, h_of(m))
    cq = c.program(x)
    assert cq.shape[1] < q.shape[1] and cq.shape[0] < q.shape[0]
    sol = c.expand(x, solve_clarabel(cq, TIGHT))
    assert sol.z.shape == (q.shape[1],)
    assert abs(sol.objective - ref.objective) <= 1e-7 * abs(ref.objective)
    assert abs(q.q @ sol.z - sol.objective) <= 1e-9 * abs(ref.objective)
    assert sol.status is SolveStatus.OPTIMAL
    assert max(q.residuals(sol.z).values()) <= 1e-7
    stationarity = q.q + q.A.T @ sol.dual
    assert np.max(np.abs(stationarity)) <= 1e-6 * (1 + np.max(np.abs(sol.dual)))


def test_eliminated_positions_follow_the_dynamics_exactly():
    """Each eliminated position is the second-difference recursion of the kept ones."""
    m = MISSIONS[0]
    _, q, _ = screened(m)
    el = condensing_elimination(q, 8)
    c = build(q, el, h_of(m))
    x = c.scaled(q, h_of(m))
    z = c.expand(x, solve_clarabel(c.program(x))).z
    span = q.span("dynamics")
    rows = (q.b - q.A @ z)[el.rows]
    assert np.all(el.rows >= span.start) and np.all(el.rows < span.stop)
    assert np.max(np.abs(rows)) <= 1e-12 * (1 + np.max(np.abs(q.b)))


def test_the_condensed_matrix_does_not_change_with_tf():
    """In the build's time units a new tf moves only b and q (kept solvers' scaling)."""
    m = MISSIONS[1]
    p = build_program(m)
    c = build(p, condensing_elimination(p, 16), h_of(m))
    for factor in (0.8, 1.3):
        other = m.with_tf(factor * m.tf)
        p2 = build_program(other)
        assert not np.allclose(p2.A.data, p.A.data)  # dt^2/2 is in the raw program
        x2 = c.scaled(p2, h_of(other))
        np.testing.assert_allclose(
            c.program(x2).A.data, c.program0.A.data, rtol=1e-12, atol=1e-15
        )
        assert not np.allclose(c.program(x2).b, c.program0.b)


def test_infeasible_condensed_certificate_certifies_the_full_program():
    """A waypoint out of reach: the expanded dual is a certificate of the full rows."""
    base = MISSIONS[0]
    far = Waypoint(0.2, np.array([2.4, 2.4, 2.9]))
    m = dataclasses.replace(base, waypoints=(far,), corridors=(), tf=0.6, steps=30)
    p = build_program(m)
    assert not solve_clarabel(p).status.feasible
    c = build(p, condensing_elimination(p, 8), h_of(m))
    x = c.scaled(p, h_of(m))
    sol = c.expand(x, solve_clarabel(c.program(x)))
    assert not sol.status.feasible
    y = sol.dual
    assert p.b @ y < 0
    assert np.max(np.abs(p.A.T @ y)) <= 1e-6 * abs(p.b @ y)


def test_condensing_is_chosen_only_where_it_shrinks_the_program():
    """Every room row: not worth it; the screened program: a block length chosen."""
    m = offboard.load_mission("table_4_2").with_steps(50)
    p, q, _ = screened(m)
    assert choose(p, condensing_elimination, h_of(m)) is None
    c = choose(q, condensing_elimination, h_of(m))
    assert c is not None
    assert c.size <= condensing.WORTH * (q.A.nnz + q.shape[1])


def test_the_planner_condenses_screened_solves_and_matches_every_row():
    """Through `offboard.plan`: a condensing kept for the screened structure."""
    m = offboard.load_mission("table_4_2").with_steps(60)
    with PROGRAMS.scratch():
        first = offboard.plan(m)
        second = offboard.plan(m)
        with PROGRAMS.checkout(m) as (ws, _):
            kept = ws.screen.reduced.solvers.get("condensing")
    full = offboard.plan(m, offboard.PlannerSettings(screen=False))
    assert isinstance(kept, condensing.Condensing)
    assert kept.solvers, "the condensed program's solver is kept"
    assert abs(second.fuel - full.fuel) <= 1e-7 * full.fuel
    assert abs(first.fuel - full.fuel) <= 1e-7 * full.fuel


def test_an_inaccurate_kept_answer_is_solved_again_by_a_new_solver():
    """A kept solver's answer over the equality tolerance is re-solved afresh.

    The new solver is kept instead; a new solver's own answer stands.
    """
    m = MISSIONS[2]
    _, q, _ = screened(m)
    calls = []
    spoil = {"next": False}

    def solve(p, slots):
        sol = solve_clarabel(p, ClarabelSettings(), slots)
        calls.append(id(slots))
        if spoil["next"]:  # this answer off the equalities by 1e-3
            spoil["next"] = False
            z = sol.z.copy()
            z[3] += 1e-3  # r_1: in the start-velocity rows
            return dataclasses.replace(sol, z=z)
        return sol

    slots: dict = {}
    condensed_solve(q, slots, condensing_elimination, h_of(m), solve)
    assert len(calls) == 1  # a new solver's answer stands
    spoil["next"] = True
    sol = condensed_solve(q, slots, condensing_elimination, h_of(m), solve)
    c = slots["condensing"]
    assert len(calls) == 3 and calls[1] != calls[2]
    assert c.solvers, "the second solver is the one kept"
    eq = np.abs((q.b - q.A @ sol.z)[: q.n_zero]).max()
    assert eq <= condensing.VELOCITY_TOL * m.dt


def test_a_failed_condensed_solve_is_solved_as_it_is():
    """A condensed solve without an answer: the program itself, on its own slots."""
    m = MISSIONS[2]
    _, q, ref = screened(m)
    seen = []

    def solve(p, slots):
        seen.append(p.shape)
        if p.shape != q.shape:  # the condensed program
            raise SolverFailed("clarabel", "InsufficientProgress", p)
        return solve_clarabel(p, ClarabelSettings(), slots)

    slots: dict = {}
    sol = condensed_solve(q, slots, condensing_elimination, h_of(m), solve)
    assert seen[0] != q.shape and seen[1] == q.shape
    assert abs(sol.objective - ref.objective) <= 1e-7 * abs(ref.objective)
