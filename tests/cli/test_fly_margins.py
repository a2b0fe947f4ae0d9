"""``offboard fly``: margins-infeasible missions, --stretch, solver trouble as outcomes.

No vehicle is needed: the mission is planned before the vehicle is dialled,
so every refusal below comes back from a link nobody answers (with the
default 10 s connect deadline it would otherwise end ``no_vehicle``).

Solver trouble has no natural trigger on these missions (the planner
retries a failed solve on rescaled data, `offboard.planning.solve.trouble`; the
fuzz of ``tools/fuzz_fly.py`` met none), so the tests make the real
Clarabel backend fail (`SolverFailed`, as on its ``NumericalError``) while
one stage runs: the mission's plan, the diagnosis' deletion filter, the
minimum-tf search, the take-off and landing plans. The retry on rescaled
data runs for real, and fails too.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import threading

import numpy as np
import pytest
import thesis_like

import offboard.flight_plan.build as build
import offboard.flight_plan.stretch as stretch
import offboard.planning.diagnosis as diagnosis
from offboard.cli.main import main
from offboard.flight.config import FlyConfig
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.runner import Runner
from offboard.mission.file import load_mission, resolve_mission
from offboard.planning import SolverFailed
from offboard.planning.backends import BACKENDS, REFERENCE
from offboard.vehicle.file import load_vehicle

NOBODY = "udpin:127.0.0.1:0"
"""A local link no vehicle answers."""
PROFILES = ("cf1-2014", "cf21")


def tight_mission(profile: str, folder):
    """A thesis-like mission feasible as written, infeasible with the margins."""
    for seed in range(100):
        path = thesis_like.thesis_like_mission(seed, profile, folder)
        runner = Runner(FlyConfig(mission=str(path), connect=NOBODY, profile=profile))
        try:
            runner.plan_mission()
        except FlightEnded as end:
            if end.outcome is Outcome.MARGINS_INFEASIBLE:
                return path
        finally:
            runner.vehicle.close()
    raise AssertionError(f"no margins-infeasible thesis-like mission for {profile}")


@pytest.fixture(scope="module", params=PROFILES)
def tight(request, tmp_path_factory):
    """(profile, path) of a mission only the flight's margins make infeasible."""
    return request.param, tight_mission(request.param, tmp_path_factory.mktemp("m"))


def fly_json(*args: str) -> tuple[int, dict, str]:
    """``offboard fly ... --json`` in this process: (exit code, summary, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["fly", *args, "--connect", NOBODY, "--json"])
    return code, json.loads(out.getvalue()), err.getvalue()


def test_fly_says_margins_infeasible_before_dialling_the_vehicle(tight):
    profile, path = tight
    code, summary, stderr = fly_json(str(path), "--profile", profile)
    assert code == 1
    assert summary["outcome"] == "margins_infeasible"
    reason = summary["reason"]
    assert "is feasible as written but infeasible with the flight's margins" in reason
    v = load_vehicle(profile)  # 10 % for the feedback + the vehicle's uncertainty
    share = 0.1 + v.thrust_uncertainty * v.thrust_max_n / (
        v.thrust_max_n - v.thrust_min_n
    )
    thrust = f"thrust margin {100 * share:g} %"
    for margin in (thrust, "tilt margin 5 deg", "jerk limit 7 m/s^3"):
        assert margin in reason
    assert "the minimum tf under the margins is" in reason and "--stretch" in reason
    assert "Traceback" not in stderr
    assert main(["plan", str(path)]) == 0  # offboard plan solves it


def test_stretch_flies_the_announced_tf_and_says_so(tight):
    """--stretch: one line (tf as written -> flown), then it dials the vehicle."""
    profile, path = tight
    written = load_mission(path)
    lines: list[str] = []
    config = FlyConfig(mission=str(path), connect=NOBODY, profile=profile,
                       stretch=True, connect_timeout_s=0.05)  # fmt: skip
    runner = Runner(config, threading.Event(), lines.append)
    summary = runner.run()
    assert summary.outcome is Outcome.NO_VEHICLE  # planned, then no vehicle
    said = [x for x in lines if x.startswith("--stretch:")]
    assert said == [
        f"--stretch: tf {written.tf:g} s -> {runner.mission.tf:g} s (the minimum "
        "under the flight's margins + 1 %; waypoint and corridor times scaled with it)"
    ]
    code, refused, _ = fly_json(str(path), "--profile", profile)
    announced = refused["reason"].split("--stretch flies it at ")[1].split(" s")[0]
    assert runner.mission.tf == float(announced) > written.tf
    assert runner.plan_mission().tf == runner.mission.tf  # planned once, kept
    for w0, w in zip(written.waypoints, runner.mission.waypoints, strict=True):
        assert w.time / runner.mission.tf == pytest.approx(w0.time / written.tf)


def test_stretch_changes_nothing_when_the_margins_fit(tmp_path):
    path = thesis_like.thesis_like_mission(0, "cf21", tmp_path)
    plans = []
    for flag in (False, True):
        config = FlyConfig(mission=str(path), connect=NOBODY, profile="cf21",
                           stretch=flag)  # fmt: skip
        runner = Runner(config)
        lines: list[str] = []
        runner.progress = lines.append
        plans.append(runner.plan_mission())
        runner.vehicle.close()
        assert runner.mission.tf == load_mission(path).tf and not lines
    assert np.array_equal(plans[0].position, plans[1].position)


@contextlib.contextmanager
def solver_fails_inside(monkeypatch, module, name: str):
    """The real Clarabel backend fails (SolverFailed) while ``module.name`` runs."""
    failing = threading.Event()
    real = BACKENDS[REFERENCE]

    def solve(*args, **kwargs):
        if failing.is_set():
            raise SolverFailed(REFERENCE, "NumericalError")
        return real.solve(*args, **kwargs)

    original = getattr(module, name)

    def inside(*args, **kwargs):
        failing.set()
        try:
            return original(*args, **kwargs)
        finally:
            failing.clear()

    with monkeypatch.context() as mp:
        mp.setitem(BACKENDS, REFERENCE, dataclasses.replace(real, solve=solve))
        mp.setattr(module, name, inside)
        yield


def mission_file(tmp_path, tf: float):
    """table_4_2 at ``tf`` s, its waypoint at half of it."""
    text = resolve_mission("table_4_2").read_text()
    text = text.replace("tf = 4.0 ", f"tf = {tf} ").replace(
        "time = 2.0", f"time = {tf / 2}"
    )
    path = tmp_path / f"table_4_2_{tf}.toml"
    path.write_text(text)
    assert load_mission(path).tf == tf
    return path


def preflight_outcome(path, profile: str = "cf1-2014", flight: bool = False):
    """The preflight's FlightEnded (mission, and with ``flight`` take-off/landing)."""
    runner = Runner(FlyConfig(mission=str(path), connect=NOBODY, profile=profile))
    try:
        p = runner.plan_mission()
        if flight:
            runner.plan_flight(p, np.array([-1.0, -1.0, 0.0]))
    except FlightEnded as end:
        return end
    finally:
        runner.vehicle.close()
    raise AssertionError("the preflight planned")


def assert_solver_failed(end: FlightEnded, stage: str) -> None:
    assert end.outcome is Outcome.SOLVER_FAILED and end.outcome.exit_code == 3
    assert end.reason.startswith(f"{stage}: solver trouble: numerical trouble")
    assert "'NumericalError', and with 'NumericalError' on the data rescaled" in (
        end.reason
    )


def test_solver_trouble_in_the_mission_plan_exits_3(monkeypatch, tmp_path):
    path = mission_file(tmp_path, 4.0)
    with solver_fails_inside(monkeypatch, stretch, "plan"):
        assert_solver_failed(preflight_outcome(path), "mission")
        code, summary, stderr = fly_json(str(path))
    assert code == 3 and summary["outcome"] == "solver_failed"
    assert "Traceback" not in stderr
    assert preflight_outcome(mission_file(tmp_path, 1.5)).outcome is not (
        Outcome.SOLVER_FAILED
    )  # the solver back: the next mission plans (here: infeasible)


def test_solver_trouble_in_the_diagnosis_is_an_outcome(monkeypatch, tmp_path):
    """Infeasible as written (tf 1.5 s): the deletion filter's solves fail."""
    path = mission_file(tmp_path, 1.5)
    plain = preflight_outcome(path)
    assert plain.outcome is Outcome.PLAN_INFEASIBLE
    assert "the minimum feasible tf for this mission is" in plain.reason
    with solver_fails_inside(monkeypatch, diagnosis, "deletion_filter"):
        assert_solver_failed(preflight_outcome(path), "mission")


def test_solver_trouble_in_the_min_tf_search_is_an_outcome(monkeypatch, tight):
    profile, path = tight
    with solver_fails_inside(monkeypatch, stretch, "margined_tf_min"):
        assert_solver_failed(preflight_outcome(path, profile), "mission")


def test_solver_trouble_in_take_off_or_landing_is_an_outcome(monkeypatch, tmp_path):
    path = mission_file(tmp_path, 4.0)
    with solver_fails_inside(monkeypatch, build, "transfer_plan"):
        end = preflight_outcome(path, flight=True)
    assert_solver_failed(end, "take-off and landing")
