"""``offboard fly --stretch`` flies a margins-infeasible random mission on the SITL.

Per profile, the first seeded thesis-like mission (`thesis_like`) that the
flight's margins make infeasible at its tf is flown by ``offboard fly
MISSION --stretch --json`` (the CLI, in this process) against a real SITL
of that profile over UDP, accelerated: it completes at the tf announced,
from the ground and back.
"""

from __future__ import annotations

import contextlib
import io
import json

import pytest
import thesis_like
from fly_harness import SPEED
from ports import free_udp_port

from offboard.cli.main import main
from offboard.demo.sitl_process import running_sitl
from offboard.flight.config import FlyConfig
from offboard.flight_plan.stretch import Margins, MarginsInfeasible, plan_with_margins
from offboard.mission.file import load_mission
from offboard.planning import InfeasibleMission, plan
from offboard.vehicle.file import load_vehicle

pytestmark = pytest.mark.timeout(120)


def flight_margins(profile: str) -> Margins:
    """FlyConfig's margins on the profile's vehicle."""
    return FlyConfig(mission="").margins(load_vehicle(profile))


def first_tight(profile: str, folder):
    for seed in range(100):
        path = thesis_like.thesis_like_mission(seed, profile, folder)
        m = load_mission(path)
        try:
            plan(flight_margins(profile).apply(m), diagnose=False)
        except InfeasibleMission:
            return path, m
    raise AssertionError(f"no margins-infeasible mission for {profile}")


@pytest.mark.flight
@pytest.mark.parametrize("profile", ["cf1-2014", "cf21"])
def test_a_stretched_random_mission_completes(profile, tmp_path):
    path, m = first_tight(profile, tmp_path)
    with pytest.raises(MarginsInfeasible) as refused:
        plan_with_margins(m, flight_margins(profile))
    tf = plan_with_margins(m, flight_margins(profile), stretch=True).plan.tf
    assert tf > m.tf
    port = free_udp_port()
    start = m.start_position
    out, err = io.StringIO(), io.StringIO()
    with running_sitl([f"udpout:127.0.0.1:{port}"], [(start[0], start[1], 0.0)],
                      profile=profile, speed=SPEED, seed=1):  # fmt: skip
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["fly", str(path), "--stretch", "--profile", profile,
                         "--connect", f"udpin:127.0.0.1:{port}", "--json"])  # fmt: skip
    summary = json.loads(out.getvalue())
    assert code == 0 and summary["outcome"] == "completed", summary["reason"]
    assert f"--stretch: tf {m.tf:g} s -> {tf:g} s" in err.getvalue()
    assert f"--stretch flies it at {tf:.2f} s" in str(refused.value)
    assert summary["segments"] == ["takeoff", "mission", "hold", "land", "touchdown"]
    assert summary["final_error_m"] < 0.1  # cf1-2014 on this edge plan: 3-6 cm
    # No tracking bound beyond the runner's own (0.5 m, else tracking_diverged):
    # a plan at the margined minimum tf + 1 % rides the margined envelope, and
    # random missions track as issue 14 measured (cf1-2014 here: 6.7-7.8 cm
    # RMS, 15-18 cm max; cf21 2.4-2.8 / 4.2-4.7 cm), that other item.
    figures = {k: summary[k] for k in ("tracking_rms_m", "tracking_max_m")}
    print(profile, m.name, f"tf {m.tf} -> {tf} s", figures)
