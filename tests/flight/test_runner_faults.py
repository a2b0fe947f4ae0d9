"""Link cuts in every phase and motion-capture dropouts, against the real SITL.

The SITL cuts its own link (``--outage T1:T2``, vehicle s, both ways) or
its motion capture (``--mocap-outage``). Checked from what the processes
leave behind: the SITL's log (mode changes with vehicle time) and tlog
(what it received), the runner's tlog (what it sent) and its summary.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import pytest
from fault_checks import (
    failsafe_time,
    last_segment,
    setpoint_stamps,
    silence_s,
    sitl_events,
)
from fly_harness import sitl_and_runner

from offboard.flight.outcome import Outcome

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]

FAILSAFE_WITHIN_S = 0.5
"""Vehicle s from the last setpoint it received to its failsafe (issue 6)."""
OUTCOME_WITHIN_S = 1.0
"""Vehicle s from the cut to the runner's named outcome (issue 6)."""


def fly_with_fault(tmp_path: Path, *sitl_args: str) -> tuple[dict, list, list, Path]:
    """Fly Table 4.2 with a SITL fault; (summary, SITL events, runner log, tlogs).

    After the runner's outcome the SITL runs on until it has logged its
    failsafe (or 3 s wall), so the vehicle's reaction is in its log.
    """
    sitl_tlog, runner_tlog = tmp_path / "sitl.tlog", tmp_path / "runner.tlog"
    with tempfile.TemporaryFile(mode="w+") as err:
        with sitl_and_runner("table_4_2", *sitl_args, "--tlog", str(sitl_tlog),
                             sitl_stderr=err, tlog=runner_tlog) as flight:  # fmt: skip
            summary = flight.runner.run().to_json()
            end = time.monotonic() + 3.0
            while time.monotonic() < end and summary["outcome"] != "completed":
                err.seek(0)
                if failsafe_time(sitl_events(err.read())) is not None:
                    break
                time.sleep(0.05)
            last_telemetry_t = flight.runner.state.last_telemetry_t
        err.seek(0)
        events = sitl_events(err.read())
    summary["_last_telemetry_t"] = last_telemetry_t
    return summary, events, flight.log, tmp_path


CUTS = {
    # phase: (outage T1:T2 in SITL vehicle s, expected last segment or None)
    "before_arming": ("1.0:4.0", None),
    "takeoff": ("3.8:6.5", "takeoff"),
    "mid_mission": ("7.5:10.0", "mission"),
    "landing": ("14.8:17.0", "land"),
}


@pytest.mark.parametrize("phase", list(CUTS))
def test_link_cut_ends_the_flight_and_the_vehicle_fails_safe(tmp_path, phase):
    """Named outcome within 1 s of the cut, failsafe within 0.5 s, no resumption."""
    window, segment = CUTS[phase]
    t1 = float(window.split(":")[0])
    summary, events, log, files = fly_with_fault(tmp_path, "--outage", window)
    assert summary["outcome"] == "telemetry_lost", (summary["reason"], log[-5:])
    assert Outcome(summary["outcome"]).exit_code != 0
    # the runner: the outcome, in vehicle time, within 1 s of the cut
    t_outcome = summary["_last_telemetry_t"] + silence_s(summary["reason"])
    assert 0.3 <= t_outcome - t1 <= OUTCOME_WITHIN_S, (t_outcome, t1)
    assert last_segment(log) == segment, log[-5:]
    # it sent no setpoint after the outcome (it has stopped commanding for good)
    sent = setpoint_stamps(files / "runner.tlog")
    assert len(sent) > 10 and sent.max() <= t_outcome + 1e-3
    # the vehicle: last setpoint it received, then its failsafe within 0.5 s
    received = setpoint_stamps(files / "sitl.tlog")
    armed = any(text == "armed" for _, text in events)
    if segment is None:
        assert not armed  # cut before arming: it never armed
    else:
        assert armed
    t_fs = failsafe_time(events)
    in_offboard = any(text == "mode OFFBOARD" for _, text in events)
    assert in_offboard == armed, events  # flying offboard when cut, or never got to
    if in_offboard:
        assert t_fs is not None, events
        assert 0 < t_fs - received.max() <= FAILSAFE_WITHIN_S, (t_fs, received.max())
    else:
        assert t_fs is None, events  # on the ground, disarmed: nothing to land
    assert received.max() <= t1 + 0.05  # nothing got through the cut
    print(f"cut {phase}: outcome {t_outcome - t1:.3f} s after the cut, failsafe "
          f"{'-' if t_fs is None else f'{t_fs - received.max():.3f} s'} after "
          f"the last setpoint")  # fmt: skip


@pytest.mark.parametrize("dropout_s", [0.05, 0.2])
def test_short_mocap_dropouts_are_predicted_through(tmp_path, dropout_s):
    """50 ms and 200 ms without mocap mid-mission: completes, tracking in bound."""
    window = f"7.5:{7.5 + dropout_s:g}"
    summary, events, log, _ = fly_with_fault(tmp_path, "--mocap-outage", window)
    assert summary["outcome"] == "completed", (summary["reason"], events, log[-5:])
    assert summary["tracking_rms_m"] < 0.15 and summary["tracking_max_m"] < 0.3
    assert summary["final_error_m"] < 0.05
    assert failsafe_time(events) is None


def test_long_mocap_dropout_aborts_safely(tmp_path):
    """1 s without mocap mid-mission: ESTIMATOR_STALE at the stale limit, failsafe."""
    summary, events, log, files = fly_with_fault(tmp_path, "--mocap-outage", "7.5:8.5")
    assert summary["outcome"] == "estimator_stale", (summary["reason"], events, log)
    age = float(summary["reason"].split("for ")[1].split(" s")[0])
    assert 0.5 <= age < 0.5 + 0.1  # the stale limit, a tick or two late
    assert last_segment(log) == "mission"
    received = setpoint_stamps(files / "sitl.tlog")
    t_fs = failsafe_time(events)
    assert t_fs is not None and 0 < t_fs - received.max() <= FAILSAFE_WITHIN_S
    assert setpoint_stamps(files / "runner.tlog").max() <= received.max() + 1e-3
