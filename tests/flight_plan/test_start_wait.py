"""The wait at the mission's start: inserted before the mission, released later."""

import numpy as np
import pytest

from offboard import plan
from offboard.flight_plan import WAIT_MAX_S, build_flight, hold_at_start, release_wait
from offboard.mission.file import load_mission

GROUND = np.array([-1.0, -1.0, 0.0])


@pytest.fixture(scope="module")
def flight():
    mission = load_mission("table_4_2")
    return mission, build_flight(mission, plan(mission), GROUND)


def starts(flight_plan) -> dict[str, float]:
    return {s.name: s.start_t for s in flight_plan.segments}


def test_the_wait_goes_before_the_mission_and_moves_the_rest(flight):
    mission, original = flight
    start = mission.start_position.copy()
    waiting = hold_at_start(original, start)
    start[:] = 0.0  # the wait holds its own copy
    names = [s.name for s in waiting.segments]
    assert names == ["takeoff", "wait", "mission", "hold", "land", "touchdown"]
    before, after = starts(original), starts(waiting)
    wait = waiting.segment("wait")
    assert wait.start_t == before["mission"] and wait.duration == WAIT_MAX_S
    assert wait.plan is None
    assert after["takeoff"] == before["takeoff"]
    for name in ("mission", "hold", "land", "touchdown"):
        assert after[name] == pytest.approx(before[name] + WAIT_MAX_S, abs=1e-12)
    ref = waiting.reference(wait.start_t + 10.0)  # hovering at the start
    np.testing.assert_allclose(ref.position, mission.start_position)
    np.testing.assert_allclose(ref.velocity, 0.0)
    np.testing.assert_allclose(ref.u, -mission.gravity)
    assert ref.segment == "wait"
    assert [s.name for s in original.segments][1] == "mission"  # unchanged


def test_releasing_the_wait_brings_the_mission_forward(flight):
    mission, original = flight
    waiting = hold_at_start(original, mission.start_position)
    wait = waiting.segment("wait")
    released = release_wait(waiting, wait.start_t + 2.5)
    after = starts(released)
    assert released.segment("wait").duration == pytest.approx(2.5)
    assert after["mission"] == pytest.approx(wait.start_t + 2.5)
    for name in ("hold", "land", "touchdown"):
        moved = starts(waiting)[name] - (WAIT_MAX_S - 2.5)
        assert after[name] == pytest.approx(moved, abs=1e-9)
    assert released.duration == pytest.approx(original.duration + 2.5, abs=1e-9)
    ref = released.reference(after["mission"] + 1e-9)
    np.testing.assert_allclose(ref.position, mission.start_position, atol=1e-6)
    assert ref.segment == "mission"


def test_a_release_outside_the_wait_is_clamped_to_it(flight):
    mission, original = flight
    waiting = hold_at_start(original, mission.start_position)
    wait = waiting.segment("wait")
    early = release_wait(waiting, wait.start_t - 5.0)
    assert early.segment("wait").duration == 0.0
    assert starts(early)["mission"] == pytest.approx(starts(original)["mission"])
    late = release_wait(waiting, wait.end_t + 100.0)
    assert starts(late) == starts(waiting)
