"""The remaining mission, the replanner's accept/reject rules and the splice."""

import dataclasses
import gc
import math
import time
from types import SimpleNamespace

import numpy as np
import pytest
from generated_missions import PROFILES, generated
from pymavlink.dialects.v20 import common

from offboard.cli.fly import replan_settings
from offboard.cli.main import build_parser
from offboard.errors import InputError
from offboard.flight_plan import build_flight, with_margins
from offboard.guidance.tracking import Envelope, TrackingController, TrackingGains
from offboard.mission.file import load_mission
from offboard.mission.model import TimeMode
from offboard.planning import InfeasibleMission, plan
from offboard.planning.formulation import socp_shape
from offboard.planning.solve.parametric import PROGRAMS
from offboard.recording import REPLANS_PATH, FlightRecorder, read_recording
from offboard.replanning import (
    Arrival,
    Replanner,
    ReplanSettings,
    remaining_mission,
    splice_start,
)
from offboard.replanning.in_flight import FlightReplanning
from offboard.replanning.target import follow_target_message, target_from_message
from protocol.codec import Codec


@pytest.fixture(scope="module")
def flown():
    """Table 4.2 with the runner's margins, and its plan."""
    m = with_margins(load_mission("table_4_2"), 0.1, math.radians(5.0))
    return m, plan(m)


def _replanner(m, p, **settings):
    s = ReplanSettings(**settings)
    return Replanner(m, p, s, time.perf_counter)


@pytest.mark.parametrize("k", [20, 30])  # before and after the waypoint (node 25)
def test_replan_from_the_planned_state_reproduces_the_tail(flown, k):
    """Principle of optimality: same grid, same state -> the plan's own tail."""
    m, p = flown
    r = _replanner(m, p)
    result = r.replan(p.t[k], p.position[k], p.velocity[k], deadline_s=10.0)
    assert result.accepted, result.reason
    assert result.remaining.mission.steps == m.steps - k
    tail_fuel = p.dt * float(np.sum(p.sigma[k:]))
    assert result.plan.fuel == pytest.approx(tail_fuel, rel=1e-6)
    assert np.abs(result.plan.position - p.position[k:]).max() < 1e-3
    assert r.plan is result.plan and r.plan_t0 == p.t[k]


@pytest.mark.parametrize("k", [12, 31])
def test_prepare_warms_the_next_replan_and_changes_nothing(flown, k):
    """`Replanner.prepare`: the replan then reuses a kept, screened structure."""
    m, p = flown
    PROGRAMS.clear()
    r, fresh = _replanner(m, p), _replanner(m, p)
    assert r.prepare(p.t[k])
    assert not r.prepare(p.t[k])  # once per shape
    assert r.plan is p and r.latencies_s == [] and r.accepted == 0
    hits = PROGRAMS.hits
    est_p, est_v = p.position[k] + 2e-3, p.velocity[k] - 1e-3
    result = r.replan(p.t[k], est_p, est_v, deadline_s=10.0)
    assert PROGRAMS.hits == hits + 1  # a data update of the prepared shape
    remaining = result.remaining.mission
    ws = PROGRAMS._free[socp_shape(remaining)][-1]
    assert ws.screen.reduced is not None and ws.uses == 3  # 2 prepared + 1
    PROGRAMS.clear()
    unprepared = fresh.replan(p.t[k], est_p, est_v, deadline_s=10.0)
    assert result.accepted and unprepared.accepted
    assert result.plan.fuel == pytest.approx(unprepared.plan.fuel, rel=1e-6)
    assert np.abs(result.plan.position - unprepared.plan.position).max() < 1e-4


def _replanned_flight(m, seconds: float) -> FlightReplanning:
    """`FlightReplanning` driven as the runner does, on the flight plan's own state.

    A tick every 10 ms of vehicle time, latencies on the wall clock, through
    the take-off and ``seconds`` of the mission.
    """
    p = plan(m)
    flight = build_flight(m, p, m.start_position - np.array([0.0, 0.0, 0.3]))
    fr = FlightReplanning(m, m, p, flight, ReplanSettings(), time.perf_counter)
    tick = 0.01

    def estimate(t: float) -> SimpleNamespace:
        ref = flight.reference(t)  # vehicle time = flight time here
        return SimpleNamespace(position_world=ref.position, velocity_world=ref.velocity)

    end = flight.segment("mission").start_t + seconds
    for k in range(round(end / tick)):
        new = fr.step(k * tick, k * tick, estimate, flight, tick)
        flight = flight if new is None else new
    return fr


def test_in_flight_replans_find_their_shapes_prepared():
    """Every replan of an undisturbed flight, the first included, is a data update.

    Table 4.3's mission has a node every 80 ms and a replan every 50 ms, so
    both the switch node due and the next one, which a replan's tick
    crosses to when it comes late enough, occur. Before the take-off
    prepared the first replan and idle ticks both nodes, one replan in five
    built its structure in flight.
    """
    m = with_margins(load_mission("table_4_3"), 0.1, math.radians(5.0))
    fr = _replanned_flight(m, 1.5)
    r = fr.replanner
    assert len(r.latencies_s) >= 25 and r.accepted == len(r.latencies_s)
    assert r.prepared_replans == len(r.latencies_s)
    assert fr.summary()["prepared"] == r.prepared_replans


@pytest.mark.parametrize("profile", PROFILES)
def test_in_flight_replans_are_prepared_on_generated_missions(profile):
    """The same on a seeded generated mission of each profile (its own dt)."""
    for seed in range(20):
        m = with_margins(generated(seed, profile), 0.1, math.radians(5.0))
        try:
            plan(m)
        except InfeasibleMission:
            continue
        break
    fr = _replanned_flight(m, 1.0)
    r = fr.replanner
    assert len(r.latencies_s) >= 15
    assert r.prepared_replans == len(r.latencies_s)


def test_in_flight_replans_run_without_the_collector():
    """The collector is off inside a flown replan and on again after it."""
    m = with_margins(load_mission("table_4_2"), 0.1, math.radians(5.0))
    p = plan(m)
    flight = build_flight(m, p, None)  # no take-off: the mission from t = 0
    fr = FlightReplanning(m, m, p, flight, ReplanSettings(), time.perf_counter)
    seen = []
    replan = fr.replanner.replan

    def recording(*args, **kwargs):
        seen.append(gc.isenabled())
        return replan(*args, **kwargs)

    fr.replanner.replan = recording

    def estimate(t: float) -> SimpleNamespace:
        ref = flight.reference(t)
        return SimpleNamespace(position_world=ref.position, velocity_world=ref.velocity)

    assert gc.isenabled()
    for k in range(12):  # 0.12 s: replans at 0 and 0.05 s, idle ticks between
        fr.step(k * 0.01, k * 0.01, estimate, flight, 0.01)
    assert seen == [False, False, False]
    assert gc.isenabled()


def test_prepare_past_the_horizon_does_nothing(flown):
    m, p = flown
    r = _replanner(m, p)
    assert not r.prepare(m.tf - 0.5 * r.settings.min_horizon_s)


def test_min_arrival_from_the_planned_state_keeps_the_minimum_time():
    """A minimum-time plan's tail: 2 % less time is infeasible, the same is the tail."""
    base = with_margins(load_mission("table_4_3"), 0.1, math.radians(5.0))
    m = dataclasses.replace(base, time_mode=TimeMode.MIN_TIME)
    p = plan(m)
    fixed = dataclasses.replace(m.with_tf(p.tf), time_mode=TimeMode.FIXED)
    r = _replanner(fixed, p, arrival=Arrival.MIN)
    k = 15
    result = r.replan(p.t[k], p.position[k], p.velocity[k], deadline_s=10.0)
    assert result.accepted and result.solves == 2  # shorter failed, same worked
    assert r.arrival_t == pytest.approx(p.tf)
    tail_fuel = p.dt * float(np.sum(p.sigma[k:]))
    assert result.plan.fuel == pytest.approx(tail_fuel, rel=1e-6)
    assert np.abs(result.plan.position - p.position[k:]).max() < 1e-3


def test_min_arrival_shortens_a_slack_fixed_time():
    """Table 4.2's 4 s has slack: a MIN replan arrives 2 % earlier."""
    base = with_margins(load_mission("table_4_2"), 0.1, math.radians(5.0))
    p = plan(base)
    r = _replanner(base, p, arrival=Arrival.MIN)
    result = r.replan(1.0, *p.sample(1.0)[:2], deadline_s=10.0)
    assert result.accepted
    assert r.arrival_t == pytest.approx(1.0 + 0.98 * 3.0)
    assert r.base.waypoints[0].time == pytest.approx(1.0 + 0.98 * 1.0)  # scaled


def test_waypoints_pass_when_they_would_fall_on_the_start(flown):
    """With dt 0.08 s the waypoint at 2 s is node 1 from 1.9 s, node 0 from 1.97 s."""
    m, p = flown
    state = p.sample(1.9)[:2]
    kept = remaining_mission(m, 1.9, *state, 27)
    assert kept.waypoints_passed == 0
    assert kept.mission.waypoints[0].time == pytest.approx(0.1)
    dt = kept.mission.dt
    assert round(kept.mission.waypoints[0].time / dt) == 1
    passed = remaining_mission(m, 1.97, *p.sample(1.97)[:2], 26)
    assert passed.waypoints_passed == 1 and passed.mission.waypoints == ()
    assert passed.mission.tf == pytest.approx(4.0 - 1.97)


def test_corridor_windows_shift_and_leave_the_start_free():
    """Table 4.3's legs 0-2 s and 2-4 s, from 1 s and from 2.5 s."""
    m = load_mission("table_4_3")
    inside = np.array([-0.2, -0.7, 1.2])  # in the south leg (y <= -0.6)
    mid = remaining_mission(m, 1.0, inside, np.array([0.0, 0.3, 0.0]), 40)
    south, east = mid.mission.corridors
    dt = mid.mission.dt
    assert (south.start, south.end) == (pytest.approx(dt / 2), pytest.approx(1.0))
    assert (east.start, east.end) == (pytest.approx(1.0), pytest.approx(3.0))
    assert mid.corridors_passed == 0
    path = plan(mid.mission).position
    assert path[: round(1.0 / dt) + 1, 1].max() <= -0.6 + 1e-6  # the leg holds
    late = remaining_mission(m, 2.5, np.array([1.0, 0.0, 1.8]), np.zeros(3), 20)
    assert late.corridors_passed == 1
    (east,) = late.mission.corridors
    assert (east.start, east.end) == (pytest.approx(late.mission.dt / 2), 1.5)


def test_start_and_final_outside_the_room_are_clipped(flown):
    m, _ = flown
    rem = remaining_mission(m, 1.0, np.array([0.0, 0.0, 3.01]), np.zeros(3), 30,
                            final_position_world=np.array([9.0, 0.0, 1.0]))  # fmt: skip
    assert rem.start_clipped and rem.final_clipped
    assert rem.mission.start_position[2] == 3.0
    assert rem.mission.final_position.tolist() == [2.5, 0.0, 1.0]


def test_rejected_replans_keep_the_last_good_plan(flown):
    """Infeasible, late and lossy are counted; max_failures in a row is a failure."""
    m, p = flown
    r = _replanner(m, p, max_failures=3)
    far = np.array([2.5, 2.5, 3.0])
    state = p.sample(3.5)[:2]
    bad = r.replan(3.5, *state, final_position_world=far, deadline_s=10.0)
    assert not bad.accepted and bad.reason == "infeasible"
    assert r.plan is p and r.plan_t0 == 0.0
    late = r.replan(1.0, *p.sample(1.0)[:2], deadline_s=0.0)
    assert late.reason == "late" and late.plan is not None and r.plan is p
    assert not r.failed
    lossy = _replanner(m, p, lossless_tol=1e-15).replan(1.0, *p.sample(1.0)[:2])
    assert lossy.reason == "lossy"
    r.replan(3.5, *state, final_position_world=far, deadline_s=10.0)
    assert r.failed and r.rejected["infeasible"] == 2 and r.rejected["late"] == 1
    good = r.replan(1.0, *p.sample(1.0)[:2], deadline_s=10.0)
    assert good.accepted and r.failures == 0
    summary = r.summary()
    assert summary["accepted"] == 1 and summary["attempts"] == 4


def test_splice_start_blends():
    p, v = splice_start(np.zeros(3), np.ones(3), np.full(3, 4.0), np.zeros(3), 0.25)
    assert p.tolist() == [1.0, 1.0, 1.0] and v.tolist() == [0.75, 0.75, 0.75]
    with pytest.raises(ValueError, match="blend"):
        splice_start(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), 1.5)


def _command(tracker_gains, limits, t, ref, est_p, est_v):
    tracker = TrackingController(tracker_gains, Envelope.from_limits(limits))
    pos, vel, u = ref
    return tracker.update(t, pos, vel, u, est_p, est_v).u_world


def test_commanded_thrust_steps_little_at_a_switch(flown):
    """The vehicle 5 cm and 5 cm/s off the plan: the PD command before and after.

    With the blend the step is the blended share of the feedback plus the
    feed-forward difference of the replanned tail (same grid: switches at
    nodes); starting from the estimate (blend 1) would step by the whole
    feedback term.
    """
    m, p = flown
    gains = TrackingGains()
    lead = 0.1
    steps = []
    r0 = _replanner(m, p)
    for earliest in (0.55, 1.23, 1.6, 2.2):
        ts = r0.switch_time(earliest)  # the next node
        assert 0 <= ts - earliest < p.dt and ts / p.dt == pytest.approx(
            round(ts / p.dt)
        )
        ref_p, ref_v, _ = p.sample(ts)
        est_p = ref_p + np.array([0.05, -0.03, 0.02])
        est_v = ref_v + np.array([-0.05, 0.02, 0.0])
        before = _command(gains, m.vehicle, ts, (ref_p, ref_v, p.sample(ts + lead)[2]),
                          est_p, est_v)  # fmt: skip
        for blend in (0.25, 1.0):
            r = _replanner(m, p, blend=blend)
            res = r.replan(ts, est_p, est_v, deadline_s=10.0)
            assert res.accepted, res.reason
            new_p, new_v, _ = r.reference(ts)
            ff = r.reference(ts + lead)[2]
            after = _command(gains, m.vehicle, ts, (new_p, new_v, ff), est_p, est_v)
            steps.append((blend, float(np.linalg.norm(after - before))))
    feedback = np.linalg.norm(
        gains.kp * [0.05, -0.03, -0.02] + gains.kd * [-0.05, 0.02, 0]
    )
    blended = [s for b, s in steps if b == 0.25]
    full = [s for b, s in steps if b == 1.0]
    assert max(blended) < 0.25 * feedback + 0.1  # m/s^2: 1 % of g for the replan
    assert np.mean(full) > 2 * np.mean(blended)


def test_first_thrust_joins_the_replaced_plan_under_a_rate_limit():
    """With jerk_max the replan's u_0 is within jerk_max dt of the u flown before.

    A noisy estimate would otherwise move the first u of a fuel-optimal
    replan by up to metres per s^2 at the switch.
    """
    m = with_margins(load_mission("table_4_2"), 0.1, math.radians(5.0), 7.0)
    p = plan(m)
    r = _replanner(m, p)
    rng = np.random.default_rng(3)
    steps = []
    for earliest in np.arange(0.1, 3.0, 0.25):
        ts = r.switch_time(earliest)
        u_before = r.reference(ts - 0.5 * r.plan.dt)[2]
        ref_p, ref_v, _ = r.reference(ts)
        est = (ref_p + rng.normal(0, 0.01, 3), ref_v + rng.normal(0, 0.02, 3))
        res = r.replan(ts, *est, deadline_s=10.0)
        if res.accepted:
            steps.append(np.linalg.norm(res.plan.accel[0] - u_before))
    assert len(steps) >= 8
    assert max(steps) <= m.vehicle.jerk_max * p.dt + 1e-6


def test_qp_backend_replans_warm_started(flown):
    """The QP backend (OSQP, warm start from the current plan) replans the tail."""
    m, p = flown
    r = _replanner(m, p, backend="qpsolvers", qp_solver="osqp", rate_hz=1.0)
    k = 30
    warm = r._warm_start(p.t[k], m.with_steps(m.steps - k).with_tf(m.tf - p.t[k]))
    assert warm.shape == (3 * (m.steps - k + 1) + 3 * (m.steps - k),)
    assert np.allclose(warm[:3], p.position[k])
    result = r.replan(p.t[k], p.position[k], p.velocity[k], deadline_s=10.0)
    assert result.accepted, result.reason
    assert result.plan.stats.backend == "qpsolvers:osqp"
    tail_fuel = p.dt * float(np.sum(p.sigma[k:]))
    assert result.plan.fuel == pytest.approx(tail_fuel, rel=0.05)  # energy optimum
    assert np.abs(result.plan.position[-1] - m.final_position).max() < 1e-3


def test_qoco_backend_replans_the_tail_as_clarabel_does(flown):
    """``--replan-backend qoco``: the same SOCP, the same tail (to solver tolerance)."""
    m, p = flown
    k = 30
    plans = {}
    for backend in ("clarabel", "qoco"):
        r = _replanner(m, p, backend=backend, rate_hz=1.0)
        result = r.replan(p.t[k], p.position[k], p.velocity[k], deadline_s=10.0)
        assert result.accepted, result.reason
        plans[backend] = result.plan
    assert plans["qoco"].stats.backend.startswith("qoco")
    assert plans["qoco"].fuel == pytest.approx(plans["clarabel"].fuel, rel=1e-5)
    assert np.abs(plans["qoco"].position - plans["clarabel"].position).max() < 1e-3
    flags = ["fly", "x", "--replan", "--replan-backend", "qoco"]
    assert replan_settings(build_parser().parse_args(flags)).backend == "qoco"


def test_fly_flags_make_the_replan_settings():

    args = build_parser().parse_args(["fly", "table_4_2", "--replan"])
    s = replan_settings(args)
    assert s.rate_hz == 20.0 and s.arrival is Arrival.FIXED and s.backend == "clarabel"
    args = build_parser().parse_args(
        ["fly", "table_4_2", "--replan", "10", "--arrival", "min",
         "--replan-backend", "qpsolvers", "--target-sysid", "42"]
    )  # fmt: skip
    s = replan_settings(args)
    assert (s.rate_hz, s.arrival, s.backend) == (10.0, Arrival.MIN, "qpsolvers")
    assert replan_settings(build_parser().parse_args(["fly", "table_4_2"])) is None
    with pytest.raises(InputError, match="--target-sysid"):
        replan_settings(build_parser().parse_args(["fly", "x", "--target-sysid", "3"]))
    with pytest.raises(InputError, match="replan.rate_hz"):
        ReplanSettings(rate_hz=0.0)


def test_follow_target_local_convention_on_the_wire():
    """lat/lon carry local NED north/east in mm, alt is up: read by pymavlink too."""
    pos, vel = np.array([1.234, -0.5, 1.7]), np.array([0.3, 0.1, -0.05])  # world ENU
    frame = Codec(42, 1).encode(follow_target_message(1500, pos, vel))
    theirs = common.MAVLink(None).parse_char(frame)
    assert theirs.get_type() == "FOLLOW_TARGET"
    assert (theirs.lat, theirs.lon) == (-500, 1234)  # north = y, east = x, in mm
    assert theirs.alt == pytest.approx(1.7)
    assert theirs.vel == pytest.approx([0.1, 0.3, 0.05])  # NED
    assert theirs.est_capabilities == 3
    (rx,) = Codec(245, 191).decode(frame)
    state = target_from_message(rx.message, 7.0)
    assert np.allclose(state.position_world, pos, atol=5e-4)
    assert np.allclose(state.velocity_world, vel, atol=1e-6)
    later, v = state.predicted(8.0)
    assert np.allclose(later, pos + vel, atol=5e-4) and np.allclose(v, vel)
    held, v = state.predicted(9.0, now=8.5)  # not heard for 1.5 s: held
    assert np.allclose(held, pos, atol=5e-4) and not v.any()


def test_accepted_replans_are_in_the_recording(tmp_path, flown):

    m, p = flown
    r = _replanner(m, p)
    path = tmp_path / "replans.rrd"
    rec = FlightRecorder(path)
    for ts in (p.t[10], p.t[20]):
        result = r.replan(ts, *p.sample(ts)[:2], deadline_s=10.0)
        assert result.accepted
        rec.log_replan(100.0 + ts, result.plan, 100.0 + ts)
    rec.close()
    back = read_recording(path)
    assert REPLANS_PATH in back.entity_paths
    assert back.rows[REPLANS_PATH] == 2
    assert back.rows["/series/position/x/replans"] == (m.steps - 10 + 1) + (
        m.steps - 20 + 1
    )
