"""The ``offboard`` and ``sitl`` commands: exit codes, stdout and stderr.

``offboard plan`` runs in-process (`offboard.cli.main.main`, its output
captured); the Table 4.2 JSON plans are shared by module-scoped fixtures.
A few tests (``flight``) run the real commands as subprocesses, so the
``python -m`` entry points and their exit codes are checked end to end.
"""

import contextlib
import io
import json
import math
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import offboard
from offboard.cli.main import main as offboard_main
from offboard.planning.solve.parametric import PROGRAMS
from sitl.cli import main as sitl_main

START = (-1.0, -1.0, 1.0)
FINAL = (1.0, 1.0, 2.0)
TABLE_4_2 = Path(offboard.__file__).parent / "mission" / "shipped" / "table_4_2.toml"
PLAN_KEYS = {
    "status",
    "tf",
    "steps",
    "fuel",
    "lossless_gap",
    "solve_ms",
    "t",
    "position",
    "velocity",
    "accel",
    "sigma",
}
HUMAN_LINES = (
    "status",
    "tf",
    "fuel",
    "lossless gap",
    "between nodes",
    "solve time",
)


@dataclass
class Run:
    """A finished command: exit code and what it printed."""

    returncode: int
    stdout: str
    stderr: str


def _in_process(main, *args: str) -> Run:
    """``main(args)`` as the command would run it: exit code, stdout, stderr.

    argparse's errors and ``--help`` end in ``SystemExit``; its code is the
    command's exit code.
    """
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code
    return Run(code, out.getvalue(), err.getvalue())


def _plan(*args: str) -> Run:
    """``offboard plan ARGS``, in-process."""
    return _in_process(offboard_main, "plan", *args)


def _run(*args: str, module: str = "offboard") -> subprocess.CompletedProcess:
    """Run ``python -m MODULE ARGS`` as a process and return it finished."""
    return subprocess.run(
        [sys.executable, "-m", module, *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _one_json(stdout: str) -> dict:
    """Parse stdout, which must be exactly one JSON object and nothing else."""
    obj, end = json.JSONDecoder().raw_decode(stdout.lstrip())
    assert stdout.lstrip()[end:].strip() == "", "stdout has more than one object"
    assert isinstance(obj, dict)
    return obj


def _human_fields(stdout: str) -> dict[str, str]:
    """The human summary as ``{label: rest of line}`` for the known labels."""
    fields = {}
    for line in stdout.splitlines():
        for label in (*HUMAN_LINES, "vs SOCP"):
            if line.startswith(label + " "):
                fields[label] = line[len(label) :].strip()
    return fields


def _fuel_of(fields: dict[str, str]) -> float:
    """The number on the ``fuel`` line, m/s."""
    match = re.fullmatch(r"([0-9.]+) m/s", fields["fuel"])
    assert match, fields["fuel"]
    return float(match.group(1))


@pytest.fixture(scope="module")
def socp_json() -> dict:
    """``offboard plan table_4_2 --json``, parsed (a first plan, as a process's)."""
    with PROGRAMS.scratch():  # no structure kept from earlier tests
        proc = _plan("table_4_2", "--json")
    assert proc.returncode == 0, proc.stderr
    return _one_json(proc.stdout)


@pytest.fixture(scope="module")
def qp_json() -> dict:
    """``offboard plan table_4_2 --backend qpsolvers --json``, parsed."""
    proc = _plan("table_4_2", "--backend", "qpsolvers", "--json")
    assert proc.returncode == 0, proc.stderr
    return _one_json(proc.stdout)


@pytest.fixture()
def bad_mass_file(tmp_path: Path) -> Path:
    """Table 4.2 with ``mass = -1.0``, written in tmp_path."""
    text = TABLE_4_2.read_text()
    bad = re.sub(r"(?m)^mass = 0\.019", "mass = -1.0", text)
    assert bad != text
    path = tmp_path / "bad_mass.toml"
    path.write_text(bad)
    return path


def test_json_has_the_documented_keys(socp_json):
    """--json prints one object with every documented key."""
    assert PLAN_KEYS <= socp_json.keys()
    assert socp_json["status"] == "optimal"


def test_json_shapes(socp_json):
    """The trajectory arrays have the shapes of N = steps intervals."""
    n = socp_json["steps"]
    assert n == 50
    assert len(socp_json["t"]) == n + 1
    assert [len(row) for row in socp_json["position"]] == [3] * (n + 1)
    assert [len(row) for row in socp_json["velocity"]] == [3] * (n + 1)
    assert [len(row) for row in socp_json["accel"]] == [3] * n
    assert len(socp_json["sigma"]) == n
    assert socp_json["t"][0] == 0.0
    assert socp_json["t"][-1] == pytest.approx(socp_json["tf"], rel=1e-12)


def test_json_fuel_and_lossless_gap(socp_json):
    """Fuel is dt * sum(sigma) and the relaxation is lossless."""
    dt = socp_json["tf"] / socp_json["steps"]
    assert socp_json["fuel"] == pytest.approx(dt * math.fsum(socp_json["sigma"]), 1e-9)
    assert socp_json["lossless_gap"] <= 1e-6


def test_json_start_and_final_positions(socp_json):
    """The plan starts and ends where the mission says."""
    assert socp_json["position"][0] == pytest.approx(START, abs=1e-6)
    assert socp_json["position"][-1] == pytest.approx(FINAL, abs=1e-6)


def test_human_summary_matches_json(socp_json):
    """The human summary has every line and prints the JSON run's numbers."""
    proc = _plan("table_4_2")
    assert proc.returncode == 0, proc.stderr
    fields = _human_fields(proc.stdout)
    assert set(HUMAN_LINES) <= fields.keys(), proc.stdout
    assert fields["status"].startswith("optimal")
    assert _fuel_of(fields) == pytest.approx(socp_json["fuel"], abs=5e-7)
    assert fields["tf"].startswith(f"{socp_json['tf']:.4f} s, 50 steps")


def test_qpsolvers_human_compares_with_socp(socp_json, qp_json):
    """--backend qpsolvers prints its fuel against the SOCP optimum."""
    proc = _plan("table_4_2", "--backend", "qpsolvers")
    assert proc.returncode == 0, proc.stderr
    fields = _human_fields(proc.stdout)
    assert "vs SOCP" in fields, proc.stdout
    match = re.fullmatch(
        r"fuel ([0-9.]+) m/s at the SOCP optimum: ([+-][0-9.]+) %", fields["vs SOCP"]
    )
    assert match, fields["vs SOCP"]
    assert float(match.group(1)) == pytest.approx(socp_json["fuel"], abs=5e-7)
    percent = 100 * (qp_json["fuel"] / socp_json["fuel"] - 1)
    assert float(match.group(2)) == pytest.approx(percent, abs=1e-3)
    assert _fuel_of(fields) == pytest.approx(qp_json["fuel"], abs=5e-7)


def test_qpsolvers_json_is_no_better_than_socp(socp_json, qp_json):
    """The QP inner approximation cannot beat the SOCP fuel optimum."""
    assert qp_json["status"] == "optimal"
    assert PLAN_KEYS <= qp_json.keys()
    assert qp_json["fuel"] >= socp_json["fuel"] * (1 - 1e-6)


def test_infeasible_tf_json():
    """--tf 1.0 is infeasible: exit 1 and a diagnosis naming the waypoint."""
    proc = _plan("table_4_2", "--tf", "1.0", "--json")
    assert proc.returncode == 1, proc.stderr
    obj = _one_json(proc.stdout)
    assert obj["status"] == "infeasible"
    diagnosis = obj["diagnosis"]
    assert "minimum feasible tf" in diagnosis["message"]
    assert isinstance(diagnosis["blocks"], list)
    assert "waypoint[0]" in diagnosis["blocks"]
    tf_min = diagnosis["tf_min"]
    assert isinstance(tf_min, float)
    assert 1.5 < tf_min < 1.6


def test_infeasible_tf_human():
    """Without --json the diagnosis goes to stderr and stdout stays empty."""
    proc = _plan("table_4_2", "--tf", "1.0")
    assert proc.returncode == 1
    assert proc.stdout == ""
    assert proc.stderr.startswith("offboard: ")
    assert "infeasible" in proc.stderr
    assert "minimum feasible tf" in proc.stderr


def test_tf_min():
    """--tf min finds the minimum feasible final time of Table 4.2."""
    proc = _plan("table_4_2", "--tf", "min", "--json")
    assert proc.returncode == 0, proc.stderr
    obj = _one_json(proc.stdout)
    assert obj["status"] == "optimal"
    assert 1.53 <= obj["tf"] <= 1.57


def test_bad_mass_human(bad_mass_file):
    """A negative mass is bad input: exit 2, stderr names file and key."""
    proc = _plan(str(bad_mass_file))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert str(bad_mass_file) in proc.stderr
    assert "[vehicle].mass" in proc.stderr


def test_bad_mass_json(bad_mass_file):
    """With --json a bad mission file gives status bad_input and the message."""
    proc = _plan(str(bad_mass_file), "--json")
    assert proc.returncode == 2
    obj = _one_json(proc.stdout)
    assert obj["status"] == "bad_input"
    message = obj["diagnosis"]["message"]
    assert str(bad_mass_file) in message
    assert "[vehicle].mass" in message


def test_unknown_mission_name():
    """A mission that is neither a file nor a shipped name is bad input."""
    proc = _plan("no_such_mission")
    assert proc.returncode == 2
    assert "no_such_mission" in proc.stderr


def test_bad_tf_word():
    """--tf with a word other than min or min_fuel is bad input."""
    proc = _plan("table_4_2", "--tf", "fast")
    assert proc.returncode == 2
    assert "--tf" in proc.stderr


def test_steps_override():
    """--steps overrides [time].steps."""
    proc = _plan("table_4_2", "--steps", "25", "--json")
    assert proc.returncode == 0, proc.stderr
    obj = _one_json(proc.stdout)
    assert obj["steps"] == 25
    assert len(obj["sigma"]) == 25
    assert len(obj["position"]) == 26


def test_help_mentions_plan():
    """The offboard --help exits 0 and lists the plan command."""
    proc = _in_process(offboard_main, "--help")
    assert proc.returncode == 0
    assert "plan" in proc.stdout


def test_sitl_bad_arguments_exit_2():
    """An unknown profile or a malformed link is refused with exit code 2."""
    assert _in_process(sitl_main, "--profile", "cf9").returncode == 2
    proc = _in_process(sitl_main, "--link", "tcp:1.2.3.4:5", "--duration", "0.1")
    assert proc.returncode == 2
    assert "tcp:1.2.3.4:5" in proc.stderr


@pytest.mark.flight
def test_the_plan_command_prints_the_in_process_plan(socp_json):
    """``python -m offboard plan --json``: exit 0 and the plan planned in-process."""
    proc = _run("plan", "table_4_2", "--json")
    assert proc.returncode == 0, proc.stderr
    obj = _one_json(proc.stdout)
    assert obj["status"] == "optimal" and PLAN_KEYS <= obj.keys()
    assert obj["fuel"] == pytest.approx(socp_json["fuel"], rel=1e-9)
    np.testing.assert_allclose(obj["position"], socp_json["position"], atol=1e-9)


@pytest.mark.flight
def test_the_plan_command_exits_1_when_infeasible_and_2_on_bad_input():
    """The process's exit codes: infeasible 1, bad input 2; the message on stderr."""
    proc = _run("plan", "table_4_2", "--tf", "1.0")
    assert proc.returncode == 1
    assert proc.stdout == ""
    assert proc.stderr.startswith("offboard: ") and "infeasible" in proc.stderr
    proc = _run("plan", "no_such_mission")
    assert proc.returncode == 2
    assert "no_such_mission" in proc.stderr


@pytest.mark.flight
def test_sitl_runs_for_a_duration_and_exits_cleanly():
    """``sitl --duration`` runs the vehicle that long in vehicle time, exits 0."""
    proc = _run("--duration", "0.5", "--speed", "5", "--link", "udpout:127.0.0.1:9",
                module="sitl")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "cf21 on udpout:127.0.0.1:9 at 5x" in proc.stderr
