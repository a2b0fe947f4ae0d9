"""Physical pre-checks: explained without a solver, and never wrong about feasibility.

`offboard.planning.physical` proves some missions infeasible before any
solve (a vehicle that cannot hover or descend, a mean thrust tilted past the
limit, a motion too long for its time). The messages are checked through
``offboard plan --json`` (exit 1, a diagnosis, not a solver status); the
verdicts are cross-checked on seeded generated missions near each boundary
against the independent CVXPY oracle (`cvxpy_oracle.solve_vectorised`).

For the mean-thrust checks the cross-check is exact: with the final
position where a constant input ``U = (v_f - v_0) / tf - g`` takes the
vehicle, the mission is feasible if and only if ``U`` is in the relaxed
thrust set, which is what the checks test; so verdict and oracle must
agree on both sides of the boundary. The reach checks are only necessary
conditions: a flagged mission must be infeasible, and unflagged feasible
ones must exist among the generated (else the test could not see a check
that refuses too much).
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from cvxpy_oracle import solve_vectorised
from fuzz_missions import SHIPPED_DIR, run_command

import offboard
from offboard.mission.model import Corridor, Mission, VehicleLimits, Waypoint
from offboard.planning.diagnosis import static_conflicts
from offboard.planning.min_time import axis_bounds, time_to_position
from offboard.planning.physical import mean_thrust_conflict, physical_conflicts

G = 9.81
BASE_TEXT = (SHIPPED_DIR / "table_4_2.toml").read_text()


def _plan_text(tmp_path, text: str) -> tuple[int | None, dict]:
    path = tmp_path / "m.toml"
    path.write_text(text)
    run = run_command("plan", path)
    assert not run.traceback, run.traceback
    return run.code, json.loads(run.stdout)


def _feasible(m: Mission) -> bool:
    """The oracle's verdict (an inaccurate answer counts as what it says)."""
    status = solve_vectorised(m).status
    assert status in {"optimal", "optimal_inaccurate", "infeasible",
                      "infeasible_inaccurate"}, status  # fmt: skip
    return status.startswith("optimal")


# ---- the case and the messages ---------------------------------------


def test_thrust_below_the_weight_cannot_hover(tmp_path):
    """thrust_max = 0.18 N on 19 g (0.186 N): exit 1, "cannot hover", no solve."""
    text = BASE_TEXT.replace("thrust_max = 0.279", "thrust_max = 0.18")
    code, out = _plan_text(tmp_path, text)
    assert code == 1 and out["status"] == "infeasible"
    d = out["diagnosis"]
    assert "cannot hover" in d["message"] and "0.1864 N" in d["message"]
    assert "thrust_max = 0.18 N is below the weight" in d["message"]
    assert "status" not in d["message"] and "clarabel" not in d["message"]
    assert d["blocks"] == ["thrust_max", "final"] and d["tf_min"] is None
    m = offboard.load_mission("table_4_2")
    weak = dataclasses.replace(
        m, vehicle=dataclasses.replace(m.vehicle, thrust_max=0.18)
    )
    with pytest.raises(offboard.InfeasibleMission) as info:
        offboard.plan(weak)
    assert info.value.diagnosis.solves == 0  # proven without a solver
    assert not _feasible(weak)


def test_a_heavy_vehicle_is_told_it_cannot_hover_and_nothing_else(tmp_path):
    """19 kg on 0.279 N: the one reason that holds at every tf, no tf searched.

    (It also cannot reach its waypoint in time, but no tf helps; found by
    tools/fuzz_missions.py: it searched ever longer tf and ended in exit 3.)
    """
    text = BASE_TEXT.replace("mass = 0.019 ", "mass = 19.0 ")
    code, out = _plan_text(tmp_path, text)
    assert code == 1
    d = out["diagnosis"]
    assert d["blocks"] == ["thrust_max", "final"] and d["tf_min"] is None
    assert d["message"].endswith("the vehicle cannot hover, at any final time.")
    assert "186.4 N" in d["message"] and "waypoint" not in d["message"]
    m = offboard.load_mission("table_4_2")
    heavy = dataclasses.replace(m, vehicle=dataclasses.replace(m.vehicle, mass=19.0))
    assert len(physical_conflicts(heavy)) > 1  # the reach checks fail too
    with pytest.raises(offboard.InfeasibleMission) as info:
        offboard.plan(heavy)
    assert info.value.diagnosis.solves == 0


def test_a_swarm_that_cannot_hover_is_told_so_per_vehicle(tmp_path):
    """A swarm file on 0.18 N: the first vehicle named, before any solve."""
    text = (SHIPPED_DIR / "swap4.toml").read_text()
    text = text.replace("thrust_max = 0.279", "thrust_max = 0.18")
    code, out = _plan_text(tmp_path, text)
    assert code == 1 and out["status"] == "infeasible"
    message = out["diagnosis"]["message"]
    assert message.startswith("mission 'swap4/cf1' is infeasible: ")
    assert "the vehicle cannot hover, at any final time" in message


def test_thrust_min_that_lifts_the_vehicle_cannot_descend(tmp_path):
    """thrust_min tilted to 45 deg still lifts more than 0.186 N: exit 1."""
    text = BASE_TEXT.replace("thrust_min = 0.028", "thrust_min = 0.27")
    code, out = _plan_text(tmp_path, text)
    assert code == 1
    message = out["diagnosis"]["message"]
    assert "neither hold its altitude nor descend" in message
    assert "still lifts 0.1909 N" in message
    assert out["diagnosis"]["blocks"] == ["thrust_min", "pointing", "final"]


def test_a_final_velocity_needing_too_much_tilt_is_timed(tmp_path):
    """A lateral final velocity: the mean thrust tilts too far at this tf."""
    text = BASE_TEXT.replace(
        "[final]\nposition = [1.0, 1.0, 2.0]\nvelocity = [0.0, 0.0, 0.0]",
        "[final]\nposition = [1.0, 1.0, 2.0]\nvelocity = [40.0, 0.0, 0.0]",
    )
    code, out = _plan_text(tmp_path, text)
    assert code == 1
    d = out["diagnosis"]
    assert (
        "at tf = 4 s" in d["message"] and "more than tilt_max_deg = 45" in d["message"]
    )
    assert d["blocks"][:2] == ["pointing", "final"]
    assert d["tf_min"] is None or d["tf_min"] > 4.0


def test_a_waypoint_too_far_for_its_time_names_the_axis_and_the_minimum_tf():
    m = offboard.load_mission("table_4_2")
    far = dataclasses.replace(m, waypoints=(Waypoint(0.4, np.array([2.4, -1.0, 1.0])),))
    (conflict,) = physical_conflicts(far)
    assert conflict.timed and conflict.blocks == ("pointing", "thrust_max",
                                                  "waypoint[0]")  # fmt: skip
    assert "x must change by 3.4 m in 0.4 s" in conflict.reason
    with pytest.raises(offboard.InfeasibleMission) as info:
        offboard.plan(far)
    d = info.value.diagnosis
    assert d.tf_min is not None and d.tf_min > far.tf
    assert f"{d.tf_min:.4g} s" in d.message
    assert not _feasible(far)


def test_copies_of_a_waypoint_are_reported_once():
    m = offboard.load_mission("table_4_2")
    w = Waypoint(0.4, np.array([2.4, -1.0, 1.0]))
    far = dataclasses.replace(m, waypoints=(w,) * 50)
    assert [c.blocks for c in static_conflicts(far)] == [
        ("pointing", "thrust_max", "waypoint[0]")
    ]


# ---- cross-checks near the boundaries ----------------------------------------


def _vehicle(rng, **fixed) -> VehicleLimits:
    mass = float(rng.uniform(0.01, 2.0))
    values = {
        "mass": mass,
        "thrust_min": 0.05 * mass * G,
        "thrust_max": 3.0 * mass * G,
        "tilt_max": math.radians(float(rng.uniform(10.0, 80.0))),
    }
    values.update({k: v(mass, values) for k, v in fixed.items()})
    return VehicleLimits(**values)


def _margin(rng) -> float:
    """A signed relative distance from a boundary: 1e-4 .. 1e-1 either side."""
    return float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-4, -1))


def _coasting(vehicle: VehicleLimits, v0, vf, tf: float, steps: int = 12) -> Mission:
    """A mission whose final state a constant input reaches: feasible iff U fits."""
    v0, vf = np.asarray(v0, float), np.asarray(vf, float)
    p0 = np.array([0.0, 0.0, 10.0])
    pf = p0 + 0.5 * (v0 + vf) * tf
    big = 1e4
    return Mission(
        vehicle=vehicle, tf=tf, steps=steps,
        room_lower=np.full(3, -big), room_upper=np.full(3, big),
        start_position=p0, start_velocity=v0, final_position=pf, final_velocity=vf,
    )  # fmt: skip


def _hover_case(rng) -> Mission:
    """thrust_max = (1 + e) x the weight; hover in place."""
    e = _margin(rng)
    v = _vehicle(rng, thrust_max=lambda mass, _: (1 + e) * mass * G)
    return _coasting(v, [0, 0, 0], [0, 0, 0], float(rng.uniform(1, 10)))


def _descend_case(rng) -> Mission:
    """thrust_min cos(tilt) = (1 + e) x the weight; hover in place."""
    e = _margin(rng)
    v = _vehicle(
        rng,
        thrust_min=lambda mass, vals: (1 + e) * mass * G / math.cos(vals["tilt_max"]),
        thrust_max=lambda mass, vals: 4.0 * mass * G / math.cos(vals["tilt_max"]),
    )
    return _coasting(v, [0, 0, 0], [0, 0, 0], float(rng.uniform(1, 10)))


def _tilt_case(rng) -> Mission:
    """A lateral velocity change whose mean thrust is tilted (1 + e) x the limit."""
    v = _vehicle(
        rng, thrust_max=lambda mass, vals: 4.0 * mass * G / math.cos(vals["tilt_max"])
    )
    e = _margin(rng)
    tilt = min(v.tilt_max * (1 + e), math.radians(89.0))
    tf = float(rng.uniform(1, 10))
    heading = float(rng.uniform(0, 2 * math.pi))
    lateral = G * math.tan(tilt) * tf  # |dv_xy| / tf = g tan(tilt)
    dv = lateral * np.array([math.cos(heading), math.sin(heading), 0.0])
    v0 = rng.uniform(-2, 2, 3)
    return _coasting(v, v0, v0 + dv, tf)


@pytest.mark.parametrize(
    "case", [_hover_case, _descend_case, _tilt_case], ids=["hover", "descend", "tilt"]
)
def test_mean_thrust_checks_agree_with_the_oracle_both_sides(case):
    rng = np.random.default_rng(20261216)
    verdicts = []
    for _ in range(8):
        m = case(rng)
        flagged = mean_thrust_conflict(m) is not None
        assert flagged == (not _feasible(m)), (m.vehicle, m.final_velocity)
        verdicts.append(flagged)
    assert any(verdicts) and not all(verdicts)  # both sides were tried


def _reach_case(rng) -> tuple[Mission, float]:
    """Rest to rest with a waypoint or corridor near its least reach time."""
    v = _vehicle(rng)
    axis = int(rng.integers(0, 3))
    lo, hi = axis_bounds(_coasting(v, [0, 0, 0], [0, 0, 0], 1.0))
    d = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 5.0))
    need = time_to_position(d, 0.0, lo[axis], hi[axis])
    ratio = float(rng.uniform(0.7, 1.6))  # the time given / the least time
    steps = 16
    at = need * ratio
    tf = max(4 * at, 2 * need + 2 * at)  # time enough to come back
    dt = tf / steps
    k = max(1, round(at / dt))
    target = np.zeros(3)
    target[axis] = d
    m = _coasting(v, [0, 0, 0], [0, 0, 0], tf, steps)
    p = m.start_position + target
    if rng.random() < 0.5:
        waypoints, corridors = (Waypoint(k * dt, p),), ()
    else:
        lower, upper = np.full(3, -np.inf), np.full(3, np.inf)
        (lower if d > 0 else upper)[axis] = p[axis]
        waypoints, corridors = (), (Corridor(k * dt, k * dt, lower, upper),)
    return dataclasses.replace(m, waypoints=waypoints, corridors=corridors), ratio


def test_reach_checks_never_refuse_a_feasible_mission():
    rng = np.random.default_rng(15)
    flagged_count = feasible_count = 0
    for _ in range(14):
        m, ratio = _reach_case(rng)
        flagged = bool(physical_conflicts(m))
        feasible = _feasible(m)
        assert not (flagged and feasible), (ratio, m.vehicle, m.waypoints, m.corridors)
        flagged_count += flagged
        feasible_count += feasible
    assert flagged_count >= 3 and feasible_count >= 3
