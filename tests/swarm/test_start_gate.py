"""The swarm's common start: every vehicle arrives, then one start for all."""

import threading
import time

import numpy as np
import pytest

from offboard import plan
from offboard.flight_plan import build_flight, hold_at_start
from offboard.mission.file import load_mission
from offboard.swarm.start_gate import ARRIVED_M, StartGate


@pytest.fixture(scope="module")
def waiting():
    """Table 4.2's flight with a wait at the mission's start; the start."""
    mission = load_mission("table_4_2")
    flight = build_flight(mission, plan(mission), np.array([-1.0, -1.0, 0.0]))
    return hold_at_start(flight, mission.start_position), mission.start_position


def test_the_start_is_the_last_arrival_plus_the_lead():
    gate = StartGate(["a", "b", "c"], lead_s=0.3)
    gate.arrive("b")
    gate.arrive("a")
    assert gate.arrived == ("b", "a") and gate.start_wall is None
    gate.arrive("b")  # again: harmless, still the first
    before = time.monotonic()
    gate.arrive("c")
    assert gate.arrived == ("b", "a", "c")
    assert gate.start_wall == pytest.approx(before + 0.3, abs=0.05)


def test_a_vehicle_arrives_only_near_its_start_and_inside_its_wait(waiting):
    flight, start = waiting
    wait = flight.segment("wait")
    gate = StartGate(["a", "b"])
    assert gate.step("a", flight, wait.start_t - 0.1, start, 1.0) is None  # too early
    assert gate.arrived == ()
    away = start + np.array([ARRIVED_M * 1.5, 0.0, 0.0])
    assert gate.step("a", flight, wait.start_t + 1.0, away, 1.0) is None
    assert gate.arrived == ()
    assert gate.step("a", flight, wait.start_t + 1.0, start, 1.0) is None
    assert gate.arrived == ("a",)  # there, but b is not


def test_every_runner_is_released_once_at_the_common_start(waiting):
    """Two runners, clocks at 1x and 3x: both missions start lead_s wall later."""
    flight, start = waiting
    wait = flight.segment("wait")
    gate = StartGate(["a", "b"], lead_s=0.2)
    ft = wait.start_t + 1.0
    assert gate.step("a", flight, ft, start, 1.0) is None
    released_b = gate.step("b", flight, ft, start, 3.0)  # the last arrival
    released_a = gate.step("a", flight, ft, start, 1.0)
    assert released_a is not None and released_b is not None
    starts = {n: f.segment("mission").start_t - ft for n, f in
              (("a", released_a), ("b", released_b))}  # fmt: skip
    assert starts["a"] == pytest.approx(0.2, abs=0.05)  # lead_s at 1x
    assert starts["b"] == pytest.approx(0.6, abs=0.15)  # lead_s at 3x
    assert gate.step("a", flight, ft + 0.01, start, 1.0) is None  # only once
    assert gate.step("b", flight, ft + 0.01, start, 3.0) is None


def test_threads_share_one_gate():
    names = [f"v{k}" for k in range(6)]
    gate = StartGate(names)
    threads = [threading.Thread(target=gate.arrive, args=(n,)) for n in names]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=5)
    assert sorted(gate.arrived) == names
    assert gate.start_wall is not None
