"""A swarm flight's summary: outcome, exit code and ``offboard swarm --json``."""

import math

import pytest

from offboard.flight.outcome import Outcome
from offboard.flight.summary import FlightSummary, LoopSummary
from offboard.swarm.summary import MissingFlight, SwarmSummary

SWARM_JSON_KEYS = [
    "outcome",
    "reason",
    "swarm",
    "vehicles",
    "planner",
    "min_separation_required_m",
    "min_separation_flown_m",
    "separation",
    "tracking_rms_m",
    "tracking_max_m",
    "rate_hz",
    "tick_cost_median_ms",
    "per_vehicle",
]
"""``offboard swarm --json``'s keys in their order (without a recording)."""


def flown(outcome: Outcome, rms: float = 0.01, reason: str = "") -> FlightSummary:
    loop = LoopSummary(1200, 99.5, 0.3, 0.1, 2.0, 0, 1.1)
    return FlightSummary(
        outcome=outcome, reason=reason, mission="swap4-cf1", profile="cf1-2014",
        flight_time_s=16.0, tracking_rms_m=rms, tracking_max_m=3 * rms,
        flight_rms_m=rms, flight_max_m=3 * rms, final_error_m=0.01,
        arrival_error_m=0.02, fuel_used=20.0, fuel_planned=19.8,
        segments=("takeoff", "wait", "mission"), loop=loop,
    )  # fmt: skip


def swarm(per: dict, completed: bool = False, reason: str = "", **more) -> SwarmSummary:
    return SwarmSummary(
        completed=completed,
        reason=reason,
        swarm="swap4",
        vehicles=tuple(per),
        planner={"method": "stacked", "min_separation_planned_m": 0.52},
        min_separation_required_m=0.45,
        min_separation_flown_m=0.5,
        separation={"mission": {"min_m": 0.5, "pair": ["cf1", "cf2"]}},
        per_vehicle=per,
        **more,
    )


def test_all_completed_is_completed_exit_0():
    s = swarm({"cf1": flown(Outcome.COMPLETED), "cf2": flown(Outcome.COMPLETED)},
              completed=True)  # fmt: skip
    assert s.outcome is Outcome.COMPLETED and s.exit_code == 0
    assert s.to_json()["outcome"] == "completed"


def test_ctrl_c_is_interrupted_exit_130():
    per = {"cf1": flown(Outcome.INTERRUPTED), "cf2": flown(Outcome.INTERRUPTED)}
    s = swarm(per, reason="interrupted")
    assert s.outcome is Outcome.INTERRUPTED and s.exit_code == 130
    assert s.to_json()["outcome"] == "failed"


def test_the_first_vehicle_that_failed_names_the_outcome():
    per = {
        "cf1": flown(Outcome.COMPLETED),
        "cf2": MissingFlight("runner_died"),
        "cf3": flown(Outcome.TRACKING_DIVERGED),
        "cf4": flown(Outcome.TELEMETRY_LOST),
    }
    s = swarm(per, reason="cf3 ended tracking_diverged (error 0.6 m)")
    assert s.outcome is Outcome.TRACKING_DIVERGED and s.exit_code == 1


def test_runners_that_died_without_a_summary_are_telemetry_lost():
    s = swarm({"cf1": flown(Outcome.COMPLETED), "cf2": MissingFlight("runner_died")},
              reason="cf2 ended runner_died ()")  # fmt: skip
    assert s.outcome is Outcome.TELEMETRY_LOST and s.exit_code == 1


def test_swarm_json_keys_in_order_and_per_vehicle_values():
    per = {
        "cf1": flown(Outcome.COMPLETED, rms=0.01),
        "cf2": MissingFlight("no_summary"),
    }
    doc = swarm(per, reason="cf2 ended no_summary ()").to_json()
    assert list(doc) == SWARM_JSON_KEYS
    assert doc["vehicles"] == ["cf1", "cf2"]
    assert doc["tracking_rms_m"] == {"cf1": 0.01, "cf2": None}
    assert doc["tracking_max_m"] == {"cf1": pytest.approx(0.03), "cf2": None}
    assert doc["rate_hz"] == {"cf1": 99.5, "cf2": None}
    assert doc["tick_cost_median_ms"] == {"cf1": 1.1, "cf2": None}
    assert doc["per_vehicle"]["cf1"] == per["cf1"].to_json()
    assert doc["per_vehicle"]["cf2"] == {"outcome": "no_summary", "reason": ""}
    assert doc["planner"]["method"] == "stacked"
    assert doc["separation"]["mission"]["pair"] == ["cf1", "cf2"]


def test_the_recording_is_named_last_when_there_is_one():
    per = {"cf1": flown(Outcome.COMPLETED)}
    doc = swarm(per, completed=True, recording="out/swarm.rrd").to_json()
    assert list(doc) == [*SWARM_JSON_KEYS, "recording"]
    assert doc["recording"] == "out/swarm.rrd"


def test_text_lines_then_one_line_per_vehicle():
    per = {"cf1": flown(Outcome.COMPLETED), "cf2": MissingFlight("runner_died", "x")}
    lines = swarm(per, reason="cf2 ended runner_died (x)").text_lines()
    keys = [k for k in SWARM_JSON_KEYS if k != "per_vehicle"]
    assert [line.split()[0] for line in lines[: len(keys)]] == keys
    assert lines[1] == f"{'reason':26s} cf2 ended runner_died (x)"
    assert lines[len(keys)].startswith("cf1: outcome completed, reason , mission ")
    assert lines[len(keys) + 1] == "cf2: outcome runner_died, reason x"
    assert len(lines) == len(keys) + 2


def test_human_lines_say_separation_and_each_vehicle():
    per = {"cf1": flown(Outcome.COMPLETED, rms=0.012), "cf2": MissingFlight()}
    lines = swarm(per, reason="cf2 ended runner_died ()").human_lines()
    assert lines[0] == "swarm            swap4: failed cf2 ended runner_died ()"
    assert lines[1] == ("separation       flown 0.500 m, planned 0.520 m, "
                        "required 0.450 m")  # fmt: skip
    assert lines[2] == ("cf1              completed    tracking rms 0.012 m max "
                        "0.036 m, 99.5 setpoints/s")  # fmt: skip
    assert lines[3].startswith("cf2              runner_died  tracking rms nan m")
    assert len(lines) == 4
    done = swarm({"cf1": flown(Outcome.COMPLETED)}, completed=True).human_lines()
    assert done[0] == "swarm            swap4: completed"
    assert math.isnan(float(lines[3].split()[4]))
