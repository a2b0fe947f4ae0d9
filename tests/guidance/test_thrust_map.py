"""Thrust maps: the fit to thesis Table 3.1 and Förster, the shipped maps, errors."""

import dataclasses
import difflib
import math
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard.guidance.thrust_map import (
    ThrustMap,
    ThrustMapError,
    load_thrust_map,
    thrust_map_names,
)
from offboard.guidance.thrust_map_fit import (
    fit_command_polynomial,
    fit_thrust_map,
    read_thrust_table,
)
from protocol.thrust import legacy_thrust_from_normalized

ROOT = Path(__file__).resolve().parents[2]
MAPS = ROOT / "offboard" / "guidance" / "thrust_maps"
TOOL = ROOT / "tools" / "fit_thrust_map.py"
G = 9.81  # m/s^2, the planner's gravity

# THESIS Table 3.1: thrust input (counts) -> mean total thrust (N).
TABLE_U = [10001, 15000, 20000, 25000, 30000, 35000, 40000, 45000, 50000, 55000]
TABLE_U += [60000]
TABLE_F = [0.028, 0.048, 0.069, 0.091, 0.113, 0.137, 0.162, 0.187, 0.218, 0.247]
TABLE_F += [0.279]
PUBLISHED = (-209780.0, 263090.0, 2870.0)  # thesis eq. 3.11
REFIT = (-214458.0, 264622.0, 2771.0)  # crazyflie.md §11 least-squares refit


def forster_total_n(u: float) -> float:
    """Förster's per-motor quadratic times 4 motors, N."""
    return 4.0 * (2.130295e-11 * u * u + 1.032633e-6 * u + 5.484560e-4)


@pytest.fixture(scope="module")
def cf1():
    return load_thrust_map("cf1-2014")


def compensated_total_n(u: float) -> float:
    """The battery-compensated firmware: 4 motors of u / 65535 x 0.12 N (notes §9)."""
    return 4.0 * 0.12 * u / 65535.0


@pytest.fixture(scope="module")
def cf21():
    return load_thrust_map("cf21-ideal")


@pytest.fixture(scope="module")
def cf21c():
    return load_thrust_map("cf21")


@pytest.fixture(scope="module", params=["cf1-2014", "cf21", "cf21-ideal"])
def shipped(request):
    return load_thrust_map(request.param)


def valid_forces(m: ThrustMap, n: int = 501) -> np.ndarray:
    return np.linspace(m.force_min_n, m.force_max_n, n)


# --- data files --------------------------------------------------------------


def test_table_csv_is_thesis_table_3_1():
    table = read_thrust_table(MAPS / "table_3_1.csv")
    assert table.commands == tuple(TABLE_U)
    assert table.forces_n == tuple(TABLE_F)
    assert "Table 3.1" in table.source


def test_forster_csv_samples_four_times_forster():
    table = read_thrust_table(MAPS / "forster_cf21.csv")
    assert table.commands == tuple(range(10000, 60001, 2500))
    for u, f in zip(table.commands, table.forces_n, strict=True):
        assert f == pytest.approx(forster_total_n(u), rel=1e-8)
    assert "Förster" in table.source


# --- the fit -----------------------------------------------------------------


def test_quadratic_fit_reproduces_eq_3_11():
    fit = fit_command_polynomial(TABLE_F, TABLE_U, 2)
    for ours, refit, published in zip(fit.coefficients, REFIT, PUBLISHED, strict=True):
        assert abs(ours - refit) < 1.0
        assert abs(ours - published) < 0.05 * abs(published)
    assert fit.r_squared > 0.999
    assert 250 < fit.max_residual < 300  # notes §11: up to 268 (published fit)


def test_linear_fit_r_squared_is_the_thesis_value():
    fit = fit_command_polynomial(TABLE_F, TABLE_U, 1)
    assert round(fit.r_squared, 3) == round(0.9944, 3)
    assert abs(fit.r_squared - 0.9944) < 5e-4


def test_fit_rejects_bad_degree():
    with pytest.raises(ValueError, match="degree"):
        fit_command_polynomial(TABLE_F[:3], TABLE_U[:3], 3)
    with pytest.raises(ValueError, match="degree"):
        fit_command_polynomial(TABLE_F, TABLE_U, 0)


@pytest.mark.parametrize(
    ("name", "csv", "degree", "command_min"),
    [
        ("cf1-2014", "table_3_1.csv", 2, 10001),
        ("cf21-ideal", "forster_cf21.csv", 4, 1000),
        ("cf21", "compensated_cf21.csv", 1, 7001),
    ],
)
def test_shipped_maps_are_the_fits_of_their_data(name, csv, degree, command_min):
    shipped = load_thrust_map(name)
    table = read_thrust_table(MAPS / csv)
    fitted = fit_thrust_map(table, degree, name, command_min)
    assert shipped.degree == degree
    assert shipped.coefficients == pytest.approx(fitted.coefficients, rel=1e-12)
    assert shipped.r_squared == pytest.approx(fitted.r_squared, rel=1e-12)
    assert (shipped.force_min_n, shipped.force_max_n) == (
        min(table.forces_n),
        max(table.forces_n),
    )
    assert (shipped.command_min_flying, shipped.command_max) == (command_min, 60000)
    assert shipped.profile == name and shipped.source == table.source


def test_shipped_names():
    assert thrust_map_names() == ["cf1-2014", "cf21", "cf21-ideal"]
    assert load_thrust_map(MAPS / "cf21.toml") == load_thrust_map("cf21")


# --- the maps against their data ---------------------------------------------


def test_round_trip_over_the_valid_range(shipped):
    for f in valid_forces(shipped):
        u = shipped.command_from_force(f)
        assert abs(shipped.force_from_command(u) - f) < 1e-3
        assert abs(shipped.force_from_command(u) - f) < 1e-9


def test_command_round_trip(shipped):
    """Every command with thrust comes back; only the map's very bottom has none."""
    round_trips = 0
    for u in np.linspace(shipped.command_min_flying, 60000, 301):
        f = shipped.force_from_command(u)
        if f > 0.0:
            assert shipped.command_from_force(f) == pytest.approx(u, abs=1e-6)
            round_trips += 1
        else:  # the cf21 map reaches zero force a few hundred counts up
            assert f == 0.0 and u < shipped.command_min_flying + 600, u
    assert round_trips >= 295


def test_cf1_against_table_3_1(cf1):
    for u, f in zip(TABLE_U, TABLE_F, strict=True):
        error = cf1.command_from_force(f) - u
        assert abs(error) <= 300 and abs(error) <= 0.01 * u


def test_cf1_inverse_is_the_smaller_root(cf1):
    c2, c1, c0 = cf1.coefficients
    assert c2 < 0 and -c1 / (2 * c2) > cf1.force_max_n  # vertex above the range
    for u in np.linspace(cf1.command_from_force(cf1.force_min_n), 59900, 50):
        roots = np.sort(np.roots([c2, c1, c0 - u]).real)
        assert cf1.force_from_command(u) == pytest.approx(roots[0], rel=1e-12)


def test_cf21_against_forster(cf21):
    for f in valid_forces(cf21, 2001):
        assert abs(forster_total_n(cf21.command_from_force(f)) - f) < 1e-3
    for u in range(10000, 60001, 500):
        assert abs(cf21.force_from_command(u) - forster_total_n(u)) < 1e-3


def test_cf21_against_the_compensated_firmware(cf21c):
    """Linear in the command: 0.4395 N at the 60000 cap (notes §14: 0.440 N)."""
    for u in range(7500, 60001, 500):
        assert cf21c.force_from_command(u) == pytest.approx(
            compensated_total_n(u), abs=1e-9
        )
    assert cf21c.force_from_command(60000) == pytest.approx(0.4395, abs=1e-4)


def test_hover_commands(cf1, cf21):
    u1 = cf1.command_from_force(0.019 * G)  # notes §11: about 44 600
    assert abs(u1 - 44600) < 100
    u21 = cf21.command_from_force(0.029 * G)  # notes §10: about 38 200
    assert abs(u21 - 38200) < 100
    for m, u, mass in [(cf1, u1, 0.019), (cf21, u21, 0.029)]:
        normalized = m.normalized_from_force(mass * G)
        assert normalized == pytest.approx(u / 60000, rel=1e-12)
        assert legacy_thrust_from_normalized(normalized) == round(u)
    assert cf1.normalized_from_force(0.019 * G) == pytest.approx(0.744, abs=0.002)


# --- clipping and extrapolation rules ----------------------------------------


def test_no_force_is_motors_off(shipped):
    for f in (0.0, -0.0, -1.0, -math.inf):
        assert shipped.command_from_force(f) == 0.0
        assert shipped.normalized_from_force(f) == 0.0


def test_small_force_keeps_the_motors_running(cf1, cf21):
    assert cf1.command_from_force(1e-9) == 10001
    assert cf1.command_from_force(0.02) == 10001
    assert 1000 <= cf21.command_from_force(1e-9) < 2000
    for m in (cf1, cf21):
        assert m.command_from_force(1e-12) >= m.command_min_flying


def test_large_force_is_capped(shipped):
    for f in (shipped.force_max_n * 1.5, 10.0, math.inf):
        assert shipped.command_from_force(f) == 60000
        assert shipped.normalized_from_force(f) == 1.0


def test_extended_map_is_increasing_and_continuous(shipped):
    forces = np.linspace(1e-6, 1.5 * shipped.force_max_n, 4001)
    commands = [shipped.command_from_force(f) for f in forces]
    assert all(b >= a for a, b in zip(commands, commands[1:], strict=False))
    for end in (shipped.force_min_n, shipped.force_max_n):
        below, above = (shipped.command_from_force(end + d) for d in (-1e-9, 1e-9))
        assert abs(above - below) < 1e-3


def test_force_from_command_limits(shipped):
    assert shipped.force_from_command(0) == 0.0
    assert shipped.force_from_command(shipped.command_min_flying - 1) == 0.0
    assert shipped.force_from_command(65535) == shipped.force_from_command(60000)
    assert shipped.force_from_command(60000) > 0.99 * shipped.force_max_n


def test_nan_is_refused(shipped):
    with pytest.raises(ValueError, match="NaN"):
        shipped.command_from_force(math.nan)
    with pytest.raises(ValueError, match="NaN"):
        shipped.force_from_command(math.nan)


def test_scaled_map(shipped):
    stronger = shipped.scaled(1.05)
    for u in np.linspace(shipped.command_min_flying, 60000, 101):
        expected = 1.05 * shipped.force_from_command(u)
        assert stronger.force_from_command(u) == pytest.approx(expected, abs=1e-12)
    for f in valid_forces(shipped, 51):
        assert stronger.command_from_force(1.05 * f) == pytest.approx(
            shipped.command_from_force(f), abs=1e-6
        )
    assert stronger.force_max_n == pytest.approx(1.05 * shipped.force_max_n)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ThrustMapError, match="factor"):
            shipped.scaled(bad)


def test_map_is_frozen(cf1):
    with pytest.raises(dataclasses.FrozenInstanceError):
        cf1.profile = "other"


# --- bad CSV files -------------------------------------------------------------


@pytest.mark.parametrize(
    ("rows", "line", "fragment"),
    [
        ("10001,0.028\n15000,abc\n20000,0.069\n", 3, "total_force_n = 'abc'"),
        ("10001,0.028\nx,0.048\n20000,0.069\n", 3, "command = 'x'"),
        ("10001,0.028,1\n15000,0.048\n20000,0.069\n", 2, "2 comma-separated"),
        ("10001,0.028\n15000,nan\n20000,0.069\n", 3, "finite"),
        ("10001,0.028\n15000,0.020\n20000,0.069\n", 3, "previous row"),
        ("10001,0.028\n10001,0.048\n20000,0.069\n", 3, "previous row"),
        ("70000,0.028\n75000,0.048\n80000,0.069\n", 2, "65535"),
        ("10001,-0.1\n15000,0.048\n20000,0.069\n", 2, ">= 0 N"),
    ],
)
def test_bad_csv_names_file_line_value(tmp_path, rows, line, fragment):
    path = tmp_path / "bad.csv"
    path.write_text(f"# source: test\n{rows}")
    with pytest.raises(ThrustMapError) as info:
        read_thrust_table(path)
    assert f"bad.csv:{line}:" in str(info.value)
    assert fragment in str(info.value)


def test_csv_too_few_rows_and_missing_file(tmp_path):
    path = tmp_path / "short.csv"
    path.write_text("command,total_force_n\n10001,0.028\n15000,0.048\n")
    with pytest.raises(ThrustMapError, match="short.csv.*at least 3"):
        read_thrust_table(path)
    with pytest.raises(ThrustMapError, match="nothere.csv"):
        read_thrust_table(tmp_path / "nothere.csv")


# --- bad map files -------------------------------------------------------------

GOOD_MAP = """
profile = "t"
source = "test"
degree = 2
coefficients = [-214458.0, 264622.0, 2771.0]
r_squared = 0.9999
[force_n]
min = 0.028
max = 0.279
[command]
min_flying = 10001
max = 60000
"""


def _write_map(tmp_path: Path, old: str, new: str) -> Path:
    assert old in GOOD_MAP
    path = tmp_path / "bad.toml"
    path.write_text(GOOD_MAP.replace(old, new))
    return path


def test_good_map_loads(tmp_path):
    m = load_thrust_map(_write_map(tmp_path, "", ""))
    assert m.coefficients == (-214458.0, 264622.0, 2771.0) and m.degree == 2


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ('source = "test"', 'source = "test"\nextra = 1', "extra = 1"),
        ('source = "test"', "", "source = None"),
        ("degree = 2", "degree = 3", "degree + 1 = 4"),
        ("degree = 2", "degree = 0", "degree = 0: expected an integer >= 1"),
        (
            "[-214458.0, 264622.0, 2771.0]",
            '[1.0, "a", 2.0]',
            "coefficients = [1.0, 'a', 2.0]: expected a list of 3 numbers",
        ),
        ("[-214458.0, 264622.0, 2771.0]", "[1e6, -1e5, 0.0]", "increasing"),
        ("min = 0.028", "min = -1.0", "[force_n].min = -1.0"),
        ("max = 0.279", "max = 0.01", "[force_n]"),
        ("min_flying = 10001", "min_flying = 0", "[command].min_flying = 0"),
        ("max = 60000", "max = 65535", "<= 60000"),
        ("r_squared = 0.9999", "r_squared = 2.0", "r_squared = 2.0"),
        ("profile = ", "profile = 1 #", "profile = 1"),
        ("[command]", "[commands]", "commands"),
        ("degree = 2", "degree = ", "valid TOML"),
    ],
)
def test_bad_map_names_file_key_value(tmp_path, old, new, fragment):
    path = _write_map(tmp_path, old, new)
    with pytest.raises(ThrustMapError) as info:
        load_thrust_map(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    assert fragment in message and "expected" in message


def test_unknown_map_name_lists_the_shipped_ones():
    with pytest.raises(ThrustMapError, match="cf1-2014, cf21"):
        load_thrust_map("cf3")


# --- the tool ------------------------------------------------------------------


def _tool(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(TOOL), *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )


@pytest.mark.flight
def test_tool_prints_both_fits():
    run = _tool(
        "offboard/guidance/thrust_maps/table_3_1.csv", "--published=-209780,263090,2870"
    )
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    linear = next(line for line in lines if line.startswith("degree 1:"))
    quadratic = next(line for line in lines if line.startswith("degree 2:"))
    assert "R^2 = 0.9942" in linear
    assert "-214458.34 F^2 + 264622.34 F + 2771.11" in quadratic
    assert "R^2 = 0.99994" in quadratic and "267 counts" in quadratic
    assert any(line.startswith("published:") for line in lines)


NUMBER = re.compile(r"([-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)")
"""A number in a map file's text (a capturing group, so `re.split` keeps it)."""


def same_map_text(ours: str, theirs: str, rel: float = 1e-9) -> bool:
    """Whether two map files read the same: equal text, numbers to ``rel``.

    Least-squares coefficients differ in their last digits between numpy
    and LAPACK builds (-214458.33955907778 vs -214458.3395590781), so the
    numbers are compared with a tight relative tolerance; everything else
    (keys, comments, the command line) must be identical.
    """
    a, b = NUMBER.split(ours), NUMBER.split(theirs)
    if len(a) != len(b) or a[0::2] != b[0::2]:
        return False
    return all(
        math.isclose(float(x), float(y), rel_tol=rel, abs_tol=0.0)
        for x, y in zip(a[1::2], b[1::2], strict=True)
    )


def _shipped_command(text: str) -> list[str]:
    """The tool's arguments recorded in a shipped map's header."""
    line = next(
        line for line in text.splitlines() if "python tools/fit_thrust_map.py" in line
    )
    words = shlex.split(line.lstrip("# "))
    assert words[:2] == ["python", "tools/fit_thrust_map.py"]
    return words[2:]


@pytest.mark.flight
@pytest.mark.parametrize("name", ["cf1-2014", "cf21", "cf21-ideal"])
def test_tool_writes_the_shipped_map(tmp_path, name):
    """The tool, run as the shipped header says, writes the shipped file.

    It runs in a scratch copy of the data's folder, so the relative paths
    (and the command line it records) are the shipped ones.
    """
    shipped = (MAPS / f"{name}.toml").read_text(encoding="utf-8")
    args = _shipped_command(shipped)
    out = tmp_path / args[args.index("--out") + 1]
    csv = Path(args[0])
    (tmp_path / csv.parent).mkdir(parents=True)
    (tmp_path / csv).write_bytes((ROOT / csv).read_bytes())
    path = os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])
    run = subprocess.run(
        [sys.executable, str(TOOL), *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": path},
    )
    assert run.returncode == 0, run.stderr
    written = out.read_text(encoding="utf-8")
    assert "Generated by tools/fit_thrust_map.py" in written
    diff = "\n".join(difflib.unified_diff(shipped.splitlines(), written.splitlines()))
    assert same_map_text(written, shipped), f"differs from the shipped {name}:\n{diff}"
    assert load_thrust_map(out).coefficients == pytest.approx(
        load_thrust_map(name).coefficients, rel=1e-9
    )


def test_map_text_comparison_catches_a_wrong_map():
    """The comparison above passes build noise only, not a different map."""
    shipped = (MAPS / "cf1-2014.toml").read_text(encoding="utf-8")
    assert same_map_text(shipped, shipped)
    noisy = shipped.replace("-214458.3395590781", "-214458.33955907778")
    assert noisy != shipped and same_map_text(noisy, shipped)
    for old, new in [
        ("-214458.3395590781", "-214458.34"),  # a coefficient off by 2e-9
        ("min_flying = 10001", "min_flying = 10000"),
        ("degree = 2", "degree = 3"),
        ('profile = "cf1-2014"', 'profile = "cf21"'),
        ("# This map: degree 2.", "# This map: degree 2"),
    ]:
        wrong = shipped.replace(old, new)
        assert wrong != shipped and not same_map_text(wrong, shipped), new


@pytest.mark.flight
def test_tool_reports_bad_input(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("10001,0.028\n15000,oops\n20000,0.069\n")
    run = _tool(str(bad))
    assert run.returncode == 2
    assert f"{bad}:2:" in run.stderr and "'oops'" in run.stderr
    unknown = _tool(
        "offboard/guidance/thrust_maps/table_3_1.csv", "--out", str(tmp_path / "x")
    )
    assert unknown.returncode == 2 and "--command-min" in unknown.stderr
