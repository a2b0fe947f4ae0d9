"""A landing planned in a worker thread from the state it was given."""

import time

import numpy as np
import pytest

from offboard.flight.landing import LandingWorker
from offboard.flight_plan import FLARE_HEIGHT
from offboard.mission.file import load_mission


def wait_done(worker: LandingWorker, timeout_s: float = 10.0) -> None:
    end = time.monotonic() + timeout_s
    while not worker.done:
        assert time.monotonic() < end, "the landing was not planned in time"
        time.sleep(0.005)


def test_the_landing_starts_where_and_when_it_was_asked_for():
    worker = LandingWorker(load_mission("table_4_2"))
    assert not worker.started and not worker.done
    position, velocity = np.array([0.5, 0.2, 1.5]), np.array([0.2, 0.0, 0.1])
    worker.start(position, velocity, 3.0)
    position[:] = 9.0  # the caller's arrays are the caller's: the worker copied
    velocity[:] = 0.0
    assert worker.started
    wait_done(worker)
    assert worker.error is None and worker.flight is not None
    flight = worker.flight
    assert [s.name for s in flight.segments] == ["land", "touchdown"]
    assert flight.segments[0].start_t == 3.0
    first = flight.reference(3.0)
    np.testing.assert_allclose(first.position, [0.5, 0.2, 1.5], atol=1e-6)
    np.testing.assert_allclose(first.velocity, [0.2, 0.0, 0.1], atol=1e-6)


def test_the_landing_ends_on_the_ground_below_at_rest():
    worker = LandingWorker(load_mission("table_4_2"))
    worker.start(np.array([-0.4, 0.8, 2.0]), np.zeros(3), 0.0)
    wait_done(worker)
    flight = worker.flight
    assert flight is not None
    land, touchdown = flight.segments
    assert touchdown.start_t == pytest.approx(land.end_t)
    flare = flight.reference(land.end_t - 1e-9)
    np.testing.assert_allclose(flare.position, [-0.4, 0.8, FLARE_HEIGHT], atol=1e-5)
    np.testing.assert_allclose(flare.velocity, 0.0, atol=1e-5)
    end = flight.reference(flight.duration + 1.0)  # after the end: held
    np.testing.assert_allclose(end.position, [-0.4, 0.8, -FLARE_HEIGHT], atol=1e-9)
    assert end.velocity[2] < 0  # sinking into the ground until disarmed


def test_a_state_the_planner_refuses_is_an_error_not_a_dead_thread():
    """Outside the room (a MissionError inside the worker): error set, no flight."""
    worker = LandingWorker(load_mission("table_4_2"))
    worker.start(np.array([50.0, 0.0, 1.0]), np.zeros(3), 0.0)
    wait_done(worker)
    assert worker.flight is None
    assert worker.error is not None and "[start].position" in worker.error
