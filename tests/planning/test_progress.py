"""A plan that takes long says so: the line after the delay, never before.

The mechanism (`offboard.planning.progress.announce_if_slow`) is tested with
a timer the test fires itself and a clock it sets, so nothing waits for
real time; one test uses the real timer thread with a zero delay, and the
command line's ``--progress-after 0`` prints the line of a real plan.
"""

import contextlib
import dataclasses
import io
import json
import threading

import pytest
from fuzz_missions import SHIPPED_DIR

import offboard
from offboard.cli.main import main
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner
from offboard.mission.model import TimeMode
from offboard.mission.swarm_file import load_swarm
from offboard.planning import progress
from offboard.planning.progress import (
    SLOW_S,
    announce_if_slow,
    mission_line,
    start_timer,
    swarm_line,
)


class FakeTimer:
    """A timer the test fires: records the delay asked for."""

    def __init__(self):
        self.delays: list[float] = []
        self.fire = None
        self.cancelled = False

    def __call__(self, delay_s, fire):
        """Start: keep ``fire`` for the test."""
        self.delays.append(delay_s)
        self.fire = fire
        return self.cancel

    def cancel(self):
        """What `announce_if_slow` calls at the end."""
        self.cancelled = True


class FakeClock:
    """A clock the test moves."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        """The time, s."""
        return self.now


def test_a_fast_plan_says_nothing():
    timer, lines = FakeTimer(), []
    with announce_if_slow("planning m (N = 50)", lines.append, timer=timer):
        pass
    assert timer.delays == [SLOW_S] and SLOW_S == 1.0
    assert timer.cancelled and lines == []


def test_a_slow_plan_says_what_then_how_long():
    timer, clock, lines = FakeTimer(), FakeClock(), []
    with announce_if_slow("planning m (N = 5000)", lines.append, 2.5,
                          clock=clock, timer=timer):  # fmt: skip
        assert timer.delays == [2.5]
        clock.now += 2.5
        timer.fire()  # the delay is over, the plan still runs
        assert lines == ["planning m (N = 5000) ..."]
        clock.now += 1.25
    assert lines[1] == "planning m (N = 5000): done in 3.8 s"
    assert len(lines) == 2 and timer.cancelled


def test_a_timer_firing_after_the_end_says_nothing():
    """The race of a plan ending as the delay runs out: no stray line."""
    timer, lines = FakeTimer(), []
    with announce_if_slow("planning m", lines.append, timer=timer):
        pass
    timer.fire()
    assert lines == []


def test_the_line_is_said_even_when_planning_fails():
    timer, lines = FakeTimer(), []
    with pytest.raises(offboard.InfeasibleMission):
        with announce_if_slow("planning m", lines.append, timer=timer):
            timer.fire()
            offboard.plan(offboard.load_mission("table_4_2").with_tf(0.5))
    assert lines[0] == "planning m ..." and lines[1].startswith("planning m: done in")


def test_the_real_timer_fires_on_its_thread():
    """`start_timer` with no delay: the line comes from the timer's thread."""
    said = threading.Event()
    where = []

    def emit(line):
        where.append((line, threading.current_thread().name))
        said.set()

    with announce_if_slow("planning m", emit, 1e-9):
        assert said.wait(30), "the timer never fired"
    assert where[0][0] == "planning m ..."
    assert where[0][1] != threading.current_thread().name
    cancel = start_timer(3600.0, lambda: where.append("late"))
    cancel()
    assert "late" not in where


def test_zero_delay_says_it_at_once():
    lines = []
    with announce_if_slow("planning m", lines.append, 0.0, timer=None):
        assert lines == ["planning m ..."]
    assert len(lines) == 2


def test_the_lines_name_the_mission_and_its_size():
    m = offboard.load_mission("table_4_1")
    assert mission_line(m) == (
        "planning table_4_1 (N = 50, fixed tf = 20 s, 2 waypoints, 3 corridors)"
    )
    assert mission_line(offboard.load_mission("box_obstacle")) == (
        "planning box_obstacle (N = 40, fixed tf = 4 s, 1 obstacle)"
    )
    free = mission_line(dataclasses.replace(m, time_mode=TimeMode.MIN_TIME))
    assert free.startswith("planning table_4_1 (N = 50, tf = min, ")
    swarm = load_swarm("swap4")
    assert swarm_line(swarm, "stacked") == (
        "planning swarm swap4 (4 vehicles, N = 40, stacked)"
    )


def test_offboard_plan_prints_the_line_on_stderr():
    """``--progress-after 0``: the line of a real plan, on stderr, JSON untouched."""
    out, err = io.StringIO(), io.StringIO()
    path = SHIPPED_DIR / "table_4_2.toml"
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["plan", str(path), "--json", "--progress-after", "0"])
    assert code == 0
    assert json.loads(out.getvalue())["status"] == "optimal"
    lines = err.getvalue().splitlines()
    assert lines[0] == (
        "offboard: planning table_4_2 (N = 50, fixed tf = 4 s, 1 waypoint) ..."
    )
    assert lines[1].startswith("offboard: planning table_4_2 (N = 50, ")
    assert "done in" in lines[1] and len(lines) == 2


def test_offboard_fly_says_it_in_its_preflight(monkeypatch):
    """``offboard fly``'s preflight plan (with the flight's margins) says it too.

    The mission is read, checked against the vehicle and its link opened as
    ``offboard fly`` does; then only the preflight plan runs (no vehicle).
    """
    monkeypatch.setattr(progress, "SLOW_S", 0.0)
    lines = []
    config = FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0")
    runner = Runner(config, threading.Event(), lines.append)
    try:
        flown = runner.plan_mission()
    finally:
        runner.vehicle.close()
    assert lines[0] == ("planning table_4_2 (N = 50, fixed tf = 4 s, 1 waypoint) ...")
    assert lines[1].startswith("planning table_4_2 (N = 50, ") and "done in" in lines[1]
    assert flown.status == "optimal"
