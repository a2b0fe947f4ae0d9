"""Missions feasible as written but not with the flight's margins: tf_min and stretch.

The minimum tf under the margins is checked against the independent CVXPY
oracle (`cvxpy_oracle`, its own formulation with the jerk limit): the
margined mission is infeasible at the tf as written and just below the
tf found (by the search's tolerance), feasible at it, and the mission as
written is feasible.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import thesis_like
from cvxpy_oracle import residuals, solve_loop

from offboard.flight_plan.stretch import (
    Margins,
    MarginsInfeasible,
    margined_tf_min,
    margins_message,
    plan_with_margins,
    stretched_tf,
)
from offboard.mission.file import load_mission
from offboard.mission.model import TimeMode
from offboard.planning import InfeasibleMission, PlannerSettings, plan

FLIGHT = Margins(thrust=0.1, tilt_rad=math.radians(5.0), jerk_max=7.0)
"""The runner's margins (`FlyConfig` defaults)."""
PROFILES = ("cf1-2014", "cf21")
TOL = PlannerSettings().tf_tolerance


def margins_infeasible(profile: str, folder, count: int = 1):
    """The first ``count`` thesis-like missions that the margins make infeasible."""
    found = []
    for seed in range(100):
        m = load_mission(thesis_like.thesis_like_mission(seed, profile, folder))
        try:
            plan(FLIGHT.apply(m), diagnose=False)
        except InfeasibleMission:
            found.append(m)
            if len(found) == count:
                return found
    raise AssertionError(f"no margins-infeasible thesis-like mission for {profile}")


@pytest.fixture(scope="module", params=PROFILES)
def tight(request, tmp_path_factory):
    """A thesis-like mission of the profile that only the margins make infeasible."""
    return margins_infeasible(request.param, tmp_path_factory.mktemp("m"))[0]


def oracle_feasible(m) -> bool:
    status = solve_loop(m).status  # the oracle with the jerk limit
    assert status in ("optimal", "infeasible"), status
    return status == "optimal"


@pytest.mark.flight  # the CVXPY oracle's solves: 2.2 s, the flight tier
def test_tf_min_under_the_margins_matches_the_oracle(tight):
    """Margined: infeasible at tf and just below tf_min, feasible at tf_min."""
    flown = FLIGHT.apply(tight)
    with pytest.raises(MarginsInfeasible) as err:
        plan_with_margins(tight, FLIGHT)
    tf_min = err.value.tf_min
    assert tf_min is not None and tf_min > tight.tf
    assert tf_min == pytest.approx(margined_tf_min(flown, PlannerSettings()))
    below = tf_min / (1 + TOL) * 0.995  # the search's bracket: [below, tf_min]
    assert tight.tf < below  # so infeasible at tf too (as written: plan solved it)
    assert oracle_feasible(flown.with_tf(tf_min))
    assert not oracle_feasible(flown.with_tf(below))


def test_the_message_names_the_margins_tf_min_and_stretch(tight):
    with pytest.raises(MarginsInfeasible) as err:
        plan_with_margins(tight, FLIGHT)
    text = str(err.value)
    assert "feasible as written" in text
    for part in ("thrust margin 10 %", "tilt margin 5 deg", "jerk limit 7 m/s^3"):
        assert part in text
    assert f"at tf = {tight.tf:g} s" in text
    assert f"{err.value.tf_min:.3f} s" in text
    assert f"--stretch flies it at {stretched_tf(err.value.tf_min):.2f} s" in text


def test_stretch_flies_at_tf_min_plus_1_percent_timed_constraints_scaled(tight):
    """The plan: tf_min + 1 % rounded up; waypoints at the same share of tf, met."""
    with pytest.raises(MarginsInfeasible) as err:
        plan_with_margins(tight, FLIGHT)
    got = plan_with_margins(tight, FLIGHT, stretch=True)
    tf = stretched_tf(err.value.tf_min)
    assert got.stretched_from == tight.tf
    assert got.plan.tf == got.flown.tf == got.written.tf == tf
    assert err.value.tf_min * 1.01 <= tf < err.value.tf_min * 1.01 + 0.01
    for w0, w in zip(tight.waypoints, got.written.waypoints, strict=True):
        assert w.time / tf == pytest.approx(w0.time / tight.tf, rel=1e-12)
        assert np.array_equal(w.position, w0.position)
    assert got.flown.vehicle == FLIGHT.apply(tight).vehicle  # the margins kept
    p = got.plan
    worst = residuals(got.flown, p.position, p.velocity, p.accel, p.sigma)
    assert max(worst.values()) < 1e-6, worst  # every constraint, jerk included


def test_without_a_need_stretch_changes_nothing(tmp_path):
    m = load_mission(thesis_like.thesis_like_mission(0, "cf21", tmp_path))
    plain = plan_with_margins(m, FLIGHT)
    stretched = plan_with_margins(m, FLIGHT, stretch=True)
    assert plain.stretched_from is None and stretched.stretched_from is None
    assert stretched.written is m and stretched.plan.tf == m.tf
    assert np.array_equal(plain.plan.position, stretched.plan.position)


def test_infeasible_as_written_gives_offboard_plans_diagnosis():
    m = load_mission("table_4_2").with_tf(1.2)
    with pytest.raises(InfeasibleMission) as err:
        plan_with_margins(m, FLIGHT, stretch=True)
    with pytest.raises(InfeasibleMission) as as_written:
        plan(m)
    assert str(err.value) == str(as_written.value)


def weak(tf: float | str = 6.0):
    """Table 4.2 on a vehicle that hovers at 93 % of its top thrust.

    The margins take 10 % of the thrust range off the top: it then cannot
    hover at all (0.1828 N < m g = 0.1864 N), at any tf.
    """
    m = load_mission("table_4_2")
    v = dataclasses.replace(m.vehicle, thrust_max=0.2)
    m = dataclasses.replace(m, vehicle=v).with_tf(float(tf) if tf != "min" else 4.0)
    if tf == "min":
        m = dataclasses.replace(m, time_mode=TimeMode.MIN_TIME)
    return m


def test_no_tf_under_the_margins_says_so():
    m = weak()
    plan(m)  # feasible as written
    with pytest.raises(MarginsInfeasible) as err:
        plan_with_margins(m, FLIGHT, stretch=True)
    assert err.value.tf_min is None
    assert "at any final time up to 100 times that" in str(err.value)


def test_a_searched_tf_is_found_under_the_margins_and_never_stretched():
    """A searched tf is longer with the margins; with none feasible, no stretch."""
    m = dataclasses.replace(load_mission("table_4_2"), time_mode=TimeMode.MIN_TIME)
    got = plan_with_margins(m, FLIGHT, stretch=True)
    assert got.stretched_from is None
    assert got.plan.tf > plan(m).tf
    tf_min = margined_tf_min(FLIGHT.apply(m), PlannerSettings())
    assert got.plan.tf == pytest.approx(tf_min)
    searched = weak("min")
    plan(searched)
    with pytest.raises(MarginsInfeasible) as err:
        plan_with_margins(searched, FLIGHT, stretch=True)
    assert err.value.tf_min is None
    assert "'min' search tries" in str(err.value)


@pytest.mark.parametrize(
    ("tf_min", "expected"),
    [(4.0, 4.04), (4.065, 4.11), (3.0, 3.03), (5.94059405940594, 6.0), (0.1, 0.11)],
)
def test_stretched_tf_is_1_percent_up_rounded_up_to_10_ms(tf_min, expected):
    assert stretched_tf(tf_min) == expected


def test_a_shipped_mission_with_a_keep_out_is_stretched_past_it():
    """box_obstacle (SCP) as shipped needs the margins' stretch; flown, it clears."""
    m = load_mission("box_obstacle")
    got = plan_with_margins(m, FLIGHT, stretch=True)
    assert got.stretched_from == m.tf < got.plan.tf
    p = got.plan
    worst = residuals(got.flown, p.position, p.velocity, p.accel, p.sigma)
    assert max(worst.values()) < 1e-6, worst
    box = m.obstacles[0]
    assert np.all(box.signed_distance(p.position) > 0)  # every node outside
    text = margins_message(m, FLIGHT, 5.0)
    assert "5.000 s (above tf as written: keep-outs are planned by sequential" in text
