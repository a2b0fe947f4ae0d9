"""A flight's summary: what ``offboard fly --json`` prints, the loop's timing, fuel."""

import math

import pytest

from offboard.flight.outcome import Outcome
from offboard.flight.summary import FlightLog, FlightSummary, LoopStats, LoopSummary

FLY_JSON_KEYS = [
    "outcome",
    "reason",
    "mission",
    "profile",
    "flight_time_s",
    "tracking_rms_m",
    "tracking_max_m",
    "flight_rms_m",
    "flight_max_m",
    "final_error_m",
    "arrival_error_m",
    "fuel_used",
    "fuel_planned",
    "segments",
    "loop",
    "takeover",
    "rejected",
    "position_source",
    "link",
    "segment_max_m",
]
"""``offboard fly --json``'s keys in their order (the command line's contract;
``position_source``, ``link`` and ``segment_max_m`` came later, appended)."""
LOOP = LoopSummary(
    ticks=1500,
    rate_hz=99.8,
    jitter_ms=0.4,
    late_mean_ms=0.2,
    late_max_ms=3.5,
    overruns=2,
    tick_cost_median_ms=0.9,
)


def summary(**changes) -> FlightSummary:
    values = dict(
        outcome=Outcome.TELEMETRY_LOST,
        reason="no telemetry for 0.512 s",
        mission="table_4_2",
        profile="cf1-2014",
        flight_time_s=14.5,
        tracking_rms_m=0.012,
        tracking_max_m=0.031,
        flight_rms_m=0.015,
        flight_max_m=0.04,
        final_error_m=0.008,
        arrival_error_m=0.011,
        fuel_used=18.9,
        fuel_planned=18.6,
        segments=("takeoff", "mission", "hold", "land", "touchdown"),
        loop=LOOP,
        rejected={"decode": {"bad_crc": 3}, "input": {}},
        position_source="vehicle",
        link="mavlink",
    )
    return FlightSummary(**(values | changes))


def test_fly_json_has_its_keys_in_order_outcome_first():
    doc = summary().to_json()
    assert list(doc) == FLY_JSON_KEYS
    assert doc["outcome"] == "telemetry_lost"
    assert doc["reason"] == "no telemetry for 0.512 s"
    assert doc["segments"] == ["takeoff", "mission", "hold", "land", "touchdown"]
    assert doc["loop"] == LOOP.to_json()
    assert doc["takeover"] is False
    assert doc["rejected"] == {"decode": {"bad_crc": 3}, "input": {}}
    assert doc["fuel_used"] == 18.9 and doc["flight_time_s"] == 14.5
    assert doc["position_source"] == "vehicle"
    assert summary(position_source=None).to_json()["position_source"] is None
    assert doc["link"] == "mavlink"
    assert summary(link="crtp").to_json()["link"] == "crtp"


def test_replan_appears_only_with_replanning_before_rejected():
    replan = {"accepted": 41, "failed": False}
    doc = summary(replan=replan, takeover=True).to_json()
    keys = list(doc)
    assert keys[keys.index("takeover") + 1 :] == [
        "replan",
        "rejected",
        "position_source",
        "link",
        "segment_max_m",
    ]
    assert doc["replan"] == replan and doc["replan"] is not replan  # a copy
    assert doc["takeover"] is True
    assert "replan" not in summary().to_json()


def test_text_lines_are_the_json_keys_aligned():
    s = summary()
    lines = s.text_lines()
    assert [line.split()[0] for line in lines] == FLY_JSON_KEYS
    assert all(line[16] == " " and line[:16].rstrip() == key
               for line, key in zip(lines, FLY_JSON_KEYS, strict=True))  # fmt: skip
    assert lines[0] == f"{'outcome':16s} telemetry_lost"


def test_loop_summary_round_trips_through_json():
    assert LoopSummary.from_json(LOOP.to_json()) == LOOP
    doc = LOOP.to_json()
    assert list(doc) == ["ticks", "rate_hz", "jitter_ms", "late_mean_ms",
                         "late_max_ms", "overruns", "tick_cost_median_ms"]  # fmt: skip
    assert doc["ticks"] == 1500.0 and doc["overruns"] == 2.0


def test_loop_summary_before_two_setpoints_is_the_tick_count_alone():
    early = LoopSummary(ticks=1)
    assert early.to_json() == {"ticks": 1.0}
    assert LoopSummary.from_json(early.to_json()) == early
    stats = LoopStats()
    stats.add(0.0, 0.001, 0.0005, 0.01)
    assert stats.summary() == LoopSummary(ticks=1)


def test_loop_stats_rate_jitter_lateness_and_overruns():
    """Ten ticks due every 10 ms: one 15 ms late (an overrun), the rest 1 ms late."""
    stats = LoopStats()
    period = 0.01
    for k in range(10):
        late = 0.015 if k == 4 else 0.001
        stats.add(k * period, k * period + late, 0.002 if k < 5 else 0.004, period)
    s = stats.summary()
    assert s.ticks == 10 and s.overruns == 1
    sent = [k * period + (0.015 if k == 4 else 0.001) for k in range(10)]
    assert s.rate_hz == pytest.approx(9 / (sent[-1] - sent[0]), rel=1e-12)
    assert s.late_max_ms == pytest.approx(15.0, rel=1e-9)
    assert s.late_mean_ms == pytest.approx((9 * 1.0 + 15.0) / 10, rel=1e-9)
    assert s.tick_cost_median_ms == pytest.approx(3.0, rel=1e-9)
    # intervals: 10 ms but 24 ms into the late tick and -4 ms out of it
    intervals = [b - a for a, b in zip(sent, sent[1:], strict=False)]
    mean = sum(intervals) / len(intervals)
    std = math.sqrt(sum((i - mean) ** 2 for i in intervals) / len(intervals))
    assert s.jitter_ms == pytest.approx(1e3 * std, rel=1e-9)


def test_fuel_is_each_mission_ticks_u_held_until_the_next_tick():
    """Fuel integrates |u| over the real spacing (a late tick keeps its fuel)."""
    log = FlightLog("table_4_2", "cf1-2014")
    log.add_tick(0.00, "takeoff", 0.01, 5.0, 1.0)  # not the mission: no fuel
    log.add_tick(0.01, "mission", 0.02, 10.0, 1.0)
    log.add_tick(0.02, "mission", 0.03, 12.0, 1.0)  # 10 m/s^2 for 10 ms
    log.add_tick(0.05, "mission", 0.01, 11.0, 1.0)  # 12 for 30 ms (late tick)
    log.add_tick(0.06, "hold", 0.004, 9.81, 0.02)  # 11 for 10 ms; hold: none
    log.add_tick(0.07, "hold", 0.005, 9.81, 0.015)
    assert log.fuel_used == pytest.approx(10 * 0.01 + 12 * 0.03 + 11 * 0.01)
    assert log.arrival_error_m == 0.004  # the hold's first error
    assert log.final_error_m == 0.015  # the hold's latest
    s = log.summary(Outcome.COMPLETED)
    assert s.tracking_max_m == pytest.approx(0.03)
    assert s.tracking_rms_m == pytest.approx(
        math.sqrt((0.02**2 + 0.03**2 + 0.01**2) / 3)
    )
    assert s.flight_max_m == pytest.approx(0.03)
    assert s.loop == LoopSummary(ticks=0)


def test_flight_time_is_armed_to_disarmed_else_nan():
    log = FlightLog("table_4_2", "cf1-2014")
    assert math.isnan(log.summary(Outcome.NO_VEHICLE).flight_time_s)
    log.armed_t = 3.25
    assert math.isnan(log.summary(Outcome.TELEMETRY_LOST).flight_time_s)  # in the air
    log.disarmed_t = 19.0
    log.reason, log.segments = "", ["takeoff", "mission"]
    s = log.summary(Outcome.COMPLETED, takeover=True, rejected={"input": {"x": 1}})
    assert s.flight_time_s == pytest.approx(15.75)
    assert s.segments == ("takeoff", "mission") and s.takeover
    assert s.rejected == {"input": {"x": 1}} and s.replan is None
    assert s.to_json()["outcome"] == "completed"


def test_each_segment_keeps_its_largest_error_but_the_touchdown():
    log = FlightLog("m", "cf21")
    ticks = [("takeoff", 0.02), ("takeoff", 0.01), ("mission", 0.03), ("hold", 0.004),
             ("land", 0.015), ("land", 0.02), ("touchdown", 0.08)]  # fmt: skip
    for k, (segment, error) in enumerate(ticks):
        log.add_tick(0.01 * k, segment, error, 9.81, 0.0)
    got = log.summary(Outcome.COMPLETED).to_json()["segment_max_m"]
    assert got == {"takeoff": 0.02, "mission": 0.03, "hold": 0.004, "land": 0.02}
