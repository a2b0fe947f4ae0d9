"""Every limit of a mission file refused, exit 2: the key, the value and the limit.

Each case runs the real command, ``offboard plan FILE --json``, in this
process (`fuzz_missions.run_command`), on Table 4.2 with one value pushed
past its limit (`offboard.mission.limits`, docs/missions.md "Limits"). The
issue's list is here too: 10^7 and 10^12 steps, a deeply nested array, a
huge file, ``mass = 1e-30``, 2000 identical corridors.
"""

import contextlib
import copy
import io
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
from fuzz_missions import SHIPPED_DIR, dumps, run_command

from offboard.cli.main import main
from offboard.mission import limits
from offboard.mission.file import load_mission, mission_from_dict
from offboard.mission.model import MissionError
from offboard.mission.swarm_file import load_swarm
from offboard.planning.solve.parametric import PROGRAMS

BASE_TEXT = (SHIPPED_DIR / "table_4_2.toml").read_text()
BASE = tomllib.loads(BASE_TEXT)
SWARM = tomllib.loads((SHIPPED_DIR / "swap4.toml").read_text())


def _doc(**sections) -> dict:
    """Table 4.2 with these top-level values or sections updated."""
    doc = copy.deepcopy(BASE)
    for key, value in sections.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            doc[key].update(value)
        else:
            doc[key] = value
    return doc


def _plan(tmp_path: Path, text: str) -> tuple[int | None, dict]:
    """``offboard plan FILE --json`` on ``text``: exit code and the JSON printed."""
    path = tmp_path / "m.toml"
    path.write_text(text)
    run = run_command("plan", path)
    assert not run.traceback, run.traceback
    return run.code, json.loads(run.stdout)


def _refused(tmp_path: Path, text: str, *parts: str) -> str:
    """Exit 2, bad input, the message holding every one of ``parts``."""
    code, out = _plan(tmp_path, text)
    assert code == 2 and out["status"] == "bad_input", out
    message = out["diagnosis"]["message"]
    for part in parts:
        assert part in message, (part, message)
    assert len(message) < 600, message  # a long value is shortened
    return message


def _corridor(i: float = 0.0) -> dict:
    return {"start": 0.0, "end": 4.0, "lower": [-2.0 - i, -2.0, 0.0],
            "upper": [2.0, 2.0, 3.0]}  # fmt: skip


LIMITED = {
    "steps 10^7": (_doc(time={"steps": 10_000_000}), "[time].steps", "10000000"),
    "steps 10^12": (
        _doc(time={"steps": 10**12}),
        "[time].steps",
        "1000000000000",
    ),
    "steps just over": (_doc(time={"steps": 5001}), "[time].steps", "5001"),
    "tf": (_doc(time={"tf": 1e6}), "[time].tf", "1000000.0"),
    "reference_tf": (
        _doc(time={"tf": "min", "reference_tf": 2e5}),
        "[time].reference_tf",
        "200000.0",
    ),
    "distinct corridors": (
        _doc(corridors=[_corridor(i / 1000) for i in range(101)]),
        "[[corridors]]",
        "101",
    ),
    "distinct waypoints": (
        _doc(
            waypoints=[
                {"time": 2.0, "position": [0.0, -1.0, 1.0 + i / 1000]}
                for i in range(101)
            ]
        ),  # fmt: skip
        "[[waypoints]]",
        "101",
    ),
    "obstacles": (
        _doc(
            obstacles=[{"kind": "box", "lo": [0.0, 0.0, 0.0], "hi": [0.1, 0.1, 0.1]}]
            * 101
        ),  # fmt: skip
        "[[obstacles]]",
        "101",
    ),
    "coordinate": (
        _doc(room={"lower": [-1e7, -2.5, 0.0]}),
        "[room].lower",
        "-10000000.0",
    ),
    "waypoint coordinate": (
        _doc(waypoints=[{"time": 2.0, "position": [2e6, "free", "free"]}]),
        "[[waypoints]][0].position",
        "2000000.0",
    ),
    "speed": (_doc(start={"velocity": [0.0, 2e3, 0.0]}), "[start].velocity", "2000"),
    "mass 1e-30": (_doc(vehicle={"mass": 1e-30}), "[vehicle].thrust_max", "9.81e-30"),
    "thrust to weight": (
        _doc(vehicle={"thrust_max": 1e3}),
        "[vehicle].thrust_max",
        "1000",
    ),
    "jerk": (_doc(vehicle={"jerk_max": 1e7}), "[vehicle].jerk_max", "10000000.0"),
}
"""name -> (document, key, value as the message shows it); each over a limit."""
LIMIT_TEXT = {
    "steps 10^7": "5000",
    "steps 10^12": "5000",
    "steps just over": "5000",
    "tf": "100000",
    "reference_tf": "100000",
    "distinct corridors": "at most 100 different",
    "distinct waypoints": "at most 100 different",
    "obstacles": "at most 100 tables",
    "coordinate": "1e+06",
    "waypoint coordinate": "1e+06",
    "speed": "1000 m/s",
    "mass 1e-30": "1000 times the weight",
    "thrust to weight": "1000 times the weight",
    "jerk": "1e+06",
}


@pytest.mark.parametrize("name", LIMITED)
def test_each_limit_is_refused_naming_key_value_and_limit(tmp_path, name):
    doc, key, value = LIMITED[name]
    message = _refused(tmp_path, dumps(doc), key, value, LIMIT_TEXT[name])
    assert "docs/missions.md, Limits" in message


@pytest.mark.parametrize(
    "sections",
    [
        {"time": {"steps": 5000}},
        {"time": {"tf": 1e5}},
        {"corridors": [_corridor(i / 1000) for i in range(100)]},
        {"room": {"lower": [-1e6, -2.5, 0.0]}},
        {"start": {"velocity": [0.0, 1e3, 0.0]}},
        {"vehicle": {"thrust_max": 0.019 * 9.81 * 999}},
        {"vehicle": {"jerk_max": 1e6}},
    ],
    ids=["steps", "tf", "corridors", "coordinate", "speed", "thrust", "jerk"],
)
def test_values_at_a_limit_are_accepted(sections):
    """A limit is inclusive: the value at it loads (nothing is planned)."""
    mission_from_dict(_doc(**sections))


def test_table_counts_are_checked_before_any_table_is_read():
    """10 001 tables: refused on the count; the bad tables beyond are never read."""
    broken = {"time": "not a number"}  # would fail if it were read
    for key in ("waypoints", "corridors"):
        doc = _doc(**{key: [broken] * (limits.MAX_TABLES + 1)})
        with pytest.raises(MissionError) as info:
            mission_from_dict(doc)
        assert info.value.key == f"[[{key}]]"
        assert f"at most {limits.MAX_TABLES} tables (it has 10001)" in str(info.value)
        assert "(10001 items" in str(info.value)  # the value is shortened
    doc = _doc(obstacles=[broken] * (limits.MAX_OBSTACLES + 1))
    with pytest.raises(MissionError, match="at most 100 tables"):
        mission_from_dict(doc)


def test_too_many_vehicles_in_a_swarm_file(tmp_path):
    doc = copy.deepcopy(SWARM)
    one = doc["vehicles"][0]
    doc["vehicles"] = [one | {"name": f"cf{k}"} for k in range(limits.MAX_VEHICLES + 1)]
    message = _refused(
        tmp_path, dumps(doc), "[[vehicles]]", f"at most {limits.MAX_VEHICLES}"
    )
    assert f"it has {limits.MAX_VEHICLES + 1}" in message
    path = tmp_path / "s.toml"
    path.write_text(dumps(doc))
    with pytest.raises(MissionError, match=r"\[\[vehicles\]\]"):
        load_swarm(path)


def test_a_huge_file_is_refused_unread(tmp_path):
    """A file over 1 MiB is refused before it is parsed (no 50 MB string)."""
    text = BASE_TEXT + "#" + "x" * limits.MAX_FILE_BYTES + "\n"
    _refused(tmp_path, text, "(file)", "1048576 bytes")
    at_limit = BASE_TEXT + "#" * (limits.MAX_FILE_BYTES - len(BASE_TEXT.encode()))
    path = tmp_path / "full.toml"
    path.write_text(at_limit)
    assert path.stat().st_size == limits.MAX_FILE_BYTES
    assert load_mission(path).steps == 50


def test_deeply_nested_array_is_refused_without_recursion_error(tmp_path):
    """100 000 nested arrays: the key, its line and the limit; no RecursionError."""
    deep = "[" * 100_000 + "]" * 100_000
    text = BASE_TEXT.replace("tf = 4.0 ", f"tf = {deep} ")
    _refused(tmp_path, text, "[time].tf (line 16)", "100000 deep", "at most 16 levels")


def test_nesting_at_the_limit_is_only_a_type_error(tmp_path):
    """[time] is a level: 15 arrays in it are read, 16 refused as nesting.

    15 are then refused as not a time; 16 on the parsed document's depth.
    """
    cases = {
        15: ("[time].tf", "expected a number"),
        16: ("time.tf[0]", "nested 17 deep", "at most 16 levels"),
    }
    for depth, parts in cases.items():
        deep = "[" * depth + "1" + "]" * depth
        text = BASE_TEXT.replace("tf = 4.0 ", f"tf = {deep} ")
        _refused(tmp_path, text, *parts)


def test_deep_tables_are_refused(tmp_path):
    """Dotted keys 20 deep nest tables, not arrays: refused on the parsed document."""
    text = BASE_TEXT + "\n[deep]\n" + ".".join(["a"] * 20) + " = 1\n"
    _refused(tmp_path, text, "deep.a.a", "at most 16 levels")


def test_two_thousand_identical_corridors_plan_as_one(tmp_path):
    """2000 copies of a corridor: the plan of one copy, one block in the program."""
    with PROGRAMS.scratch():  # each a first plan: no structure kept from the other
        one = _plan(tmp_path, dumps(_doc(corridors=[_corridor()])))
    with PROGRAMS.scratch():
        many = _plan(tmp_path, dumps(_doc(corridors=[_corridor()] * 2000)))
    assert one[0] == many[0] == 0
    assert many[1]["fuel"] == pytest.approx(one[1]["fuel"], rel=1e-9)
    np.testing.assert_allclose(many[1]["position"], one[1]["position"], atol=1e-9)
    assert many[1]["iterations"] == one[1]["iterations"]


def test_the_command_line_overrides_are_limited_too(tmp_path):
    """``--steps`` and ``--tf`` are refused as the file's keys are, named as flags."""
    path = tmp_path / "m.toml"
    path.write_text(BASE_TEXT)
    for flags, parts in (
        (["--steps", "1000000000000"], ("--steps = 1000000000000", "[2, 5000]")),
        (["--steps", "1"], ("--steps = 1", "an int >= 2")),
        (["--tf", "1e300"], ("--tf = 1e+300", "a time <= 100000 s")),
        (["--tf", "nan"], ("[time].tf = nan", "a time > 0 s")),
        (["--tf", "-1"], ("[time].tf = -1.0", "a time > 0 s")),
    ):
        run = _in_process(["plan", str(path), "--json", *flags])
        assert run[0] == 2, (flags, run)
        message = json.loads(run[1])["diagnosis"]["message"]
        assert all(p in message for p in parts), (parts, message)


def _in_process(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    return code, out.getvalue()
