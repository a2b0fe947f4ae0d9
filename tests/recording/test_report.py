"""The thesis figures render from a saved recording, headless."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from offboard import load_mission, plan
from offboard.flight_plan import build_flight
from offboard.mission.file import resolve_mission
from offboard.recording import FlightRecorder
from offboard.recording.report import FIGURES, main_report, render_report

pytestmark = [pytest.mark.timeout(120), pytest.mark.flight]
"""The flight tier: rendering every figure of two flights takes 7 s, too long
for the unit tier's minute (no process is started)."""

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
T0 = 50.0
"""Vehicle time of the flight's start, s."""


def write_flight(path: Path, mission_name: str, ticks: bool = True) -> None:
    """A planned flight and (optionally) 100 Hz fake ticks along it."""
    mission = load_mission(mission_name)
    flight = build_flight(mission, plan(mission), np.array([-1.0, -1.0, 0.0]))
    rng = np.random.default_rng(1)
    with FlightRecorder(path) as rec:
        text = resolve_mission(mission_name).read_text()
        rec.log_mission(mission, text, {"mission": mission_name})
        rec.log_flight_plan(flight, T0)
        for t in np.arange(0.0, flight.duration, 0.01) if ticks else ():
            ref = flight.reference(t)
            est = ref.position + rng.normal(0.0, 0.01, 3)
            rec.log_tick(
                T0 + t,
                ref_position=ref.position,
                ref_velocity=ref.velocity,
                est_position=est,
                est_velocity=ref.velocity + rng.normal(0.0, 0.03, 3),
                setpoint_u_world=ref.u,
                thrust_normalized=0.5,
                q_ned_frd_cmd=[1.0, 0.0, 0.0, 0.0],
                vehicle_position=ref.position,
                vehicle_velocity=ref.velocity,
                error_m=float(np.linalg.norm(ref.position - est)),
            )
        rec.log_outcome({"outcome": "completed"})


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_SIGNATURE, path
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module", params=["table_4_2", "table_4_3"])
def recording(request, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp(request.param) / "flight.rrd"
    write_flight(path, request.param)
    return path


def test_every_figure_renders(recording, tmp_path):
    written = render_report(recording, tmp_path / "figures")
    assert [p.name for p in written] == list(FIGURES)
    for path in written:
        assert path.stat().st_size > 20_000, path
        width, height = png_size(path)
        assert width >= 800 and height >= 800, path


def test_a_plan_without_a_flight_still_renders(tmp_path):
    """Every figure, from the plan alone (the flown curves are empty)."""
    path = tmp_path / "plan_only.rrd"
    write_flight(path, "table_4_2", ticks=False)
    written = render_report(path, tmp_path / "figures")
    assert [p.name for p in written] == list(FIGURES)
    for out in written:
        width, height = png_size(out)
        assert width >= 800 and height >= 800, out


@pytest.fixture(scope="module")
def one_recording(tmp_path_factory) -> Path:
    """One mission is enough for the command (the figures are tested above)."""
    path = tmp_path_factory.mktemp("command") / "flight.rrd"
    write_flight(path, "table_4_2")
    return path


def test_the_command_prints_the_figures(one_recording, tmp_path, capsys):
    assert main_report([str(one_recording), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(tmp_path / name) for name in FIGURES]
    assert main_report([str(tmp_path / "missing.rrd")]) == 2
