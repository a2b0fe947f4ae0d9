"""Mission files: documented errors and what a valid file loads into."""

import dataclasses
import math

import numpy as np
import pytest

from offboard.errors import InputError
from offboard.mission.file import (
    load_mission,
    mission_from_dict,
    resolve_mission,
    shipped_missions,
)
from offboard.mission.model import Mission, MissionError, TimeMode
from protocol.config_file import InputError as ConfigInputError
from protocol.config_file import TableReader

SHIPPED = ["table_4_1", "table_4_2", "table_4_3"]

# The base mission (table 4.2): each value is TOML text.
BASE = {
    "vehicle": {
        "mass": "0.019",
        "thrust_min": "0.028",
        "thrust_max": "0.279",
        "tilt_max_deg": "45.0",
    },
    "time": {"tf": "4.0", "steps": "50"},
    "room": {"lower": "[-2.5, -2.5, 0.0]", "upper": "[2.5, 2.5, 3.0]"},
    "start": {"position": "[-1.0, -1.0, 1.0]", "velocity": "[0.0, 0.0, 0.0]"},
    "final": {"position": "[1.0, 1.0, 2.0]", "velocity": "[0.0, 0.0, 0.0]"},
}
WP = {"time": "2.0", "position": "[0.0, -1.0, 1.5]"}
CORR = {
    "start": "0.0",
    "end": "2.0",
    "lower": '[-2.0, -2.0, "free"]',
    "upper": '[2.0, -0.6, "free"]',
}


def _toml(over=None, waypoints=(), corridors=()):
    """TOML text of BASE with ``{"section.key": text or None}`` overrides.

    None drops the key; a key without a dot is a top-level key, replacing
    the section of that name (``{"room": None}`` drops ``[room]``).
    """
    doc = {s: dict(t) for s, t in BASE.items()}
    top = {}
    for name, text in (over or {}).items():
        section, _, key = name.rpartition(".")
        if not section:
            doc.pop(key, None)
            if text is not None:
                top[key] = text
        elif text is None:
            doc[section].pop(key)
        else:
            doc.setdefault(section, {})[key] = text
    lines = [f"{k} = {v}" for k, v in top.items()]
    for section, table in doc.items():
        lines += [f"[{section}]"] + [f"{k} = {v}" for k, v in table.items()]
    for array, tables in (("waypoints", waypoints), ("corridors", corridors)):
        for table in tables:
            lines += [f"[[{array}]]"] + [f"{k} = {v}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _write(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _error(path):
    with pytest.raises(MissionError) as info:
        load_mission(path)
    return info.value


def _same(a, b):
    """Field-wise equality, NaN equal to NaN (``==`` on missions raises)."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, tuple):
        return len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    return a == b


def _wp(**kw):
    return {**WP, **kw}


def _corr(**kw):
    return {**CORR, **kw}


BAD = {
    # name: (overrides, waypoints, corridors, key, value text, expected word)
    "missing vehicle": ({"vehicle": None}, (), (), "[vehicle]", "None", "required"),
    "missing final": ({"final": None}, (), (), "[final]", "None", "required"),
    "section not a table": ({"room": "5"}, (), (), "[room]", "5", "a table"),
    "missing mass": (
        {"vehicle.mass": None},
        (),
        (),
        "[vehicle].mass",
        "None",
        "required",
    ),
    "missing waypoint time": (
        {},
        ({"position": WP["position"]},),
        (),
        "[[waypoints]][0].time",
        "None",
        "required",
    ),
    "string mass": (
        {"vehicle.mass": '"heavy"'},
        (),
        (),
        "[vehicle].mass",
        "'heavy'",
        "number",
    ),
    "bool thrust": (
        {"vehicle.thrust_max": "true"},
        (),
        (),
        "[vehicle].thrust_max",
        "True",
        "number",
    ),
    "2-vector": (
        {"start.velocity": "[0.0, 0.0]"},
        (),
        (),
        "[start].velocity",
        "[0.0, 0.0]",
        "3",
    ),
    "free start": (
        {"start.position": '["free", -1.0, 1.0]'},
        (),
        (),
        "[start].position",
        "'free'",
        "numbers",
    ),
    "string in vector": (
        {"final.velocity": '[0.0, "0", 0.0]'},
        (),
        (),
        "[final].velocity",
        "'0'",
        "numbers",
    ),
    "inf number": (
        {"vehicle.mass": "inf"},
        (),
        (),
        "[vehicle].mass",
        "inf",
        "finite",
    ),
    "typo mas": (
        {"vehicle.mass": None, "vehicle.mas": "0.019"},
        (),
        (),
        "[vehicle].mas",
        "0.019",
        "known key",
    ),
    "typo section": (
        {"vehicel.mass": "0.019"},
        (),
        (),
        "vehicel",
        "0.019",
        "known key",
    ),
    "typo top level": (
        {"nmae": '"x"'},
        (),
        (),
        "nmae",
        "'x'",
        "known key",
    ),
    "typo waypoint": (
        {},
        (_wp(tme="1.0"),),
        (),
        "[[waypoints]][0].tme",
        "1.0",
        "known key",
    ),
    "zero mass": ({"vehicle.mass": "0.0"}, (), (), "[vehicle].mass", "0.0", "> 0"),
    "negative mass": (
        {"vehicle.mass": "-1.0"},
        (),
        (),
        "[vehicle].mass",
        "-1.0",
        "> 0",
    ),
    "thrust_min > max": (
        {"vehicle.thrust_min": "0.3"},
        (),
        (),
        "[vehicle].thrust_max",
        "0.279",
        "thrust_min",
    ),
    "thrust_min = max": (
        {"vehicle.thrust_min": "0.279"},
        (),
        (),
        "[vehicle].thrust_max",
        "0.279",
        "thrust_min",
    ),
    "thrust_min zero": (
        {"vehicle.thrust_min": "0.0"},
        (),
        (),
        "[vehicle].thrust_min",
        "0.0",
        "> 0",
    ),
    "thrust_min negative": (
        {"vehicle.thrust_min": "-0.1"},
        (),
        (),
        "[vehicle].thrust_min",
        "-0.1",
        "> 0",
    ),
    "tilt 90": (
        {"vehicle.tilt_max_deg": "90.0"},
        (),
        (),
        "[vehicle].tilt_max_deg",
        "90.0",
        "90 deg",
    ),
    "tilt 120": (
        {"vehicle.tilt_max_deg": "120"},
        (),
        (),
        "[vehicle].tilt_max_deg",
        "120.0",
        "90 deg",
    ),
    "tilt 0": (
        {"vehicle.tilt_max_deg": "0.0"},
        (),
        (),
        "[vehicle].tilt_max_deg",
        "0.0",
        "0 < tilt",
    ),
    "tilt negative": (
        {"vehicle.tilt_max_deg": "-5.0"},
        (),
        (),
        "[vehicle].tilt_max_deg",
        "-5.0",
        "0 < tilt",
    ),
    "tf zero": ({"time.tf": "0.0"}, (), (), "[time].tf", "0.0", "> 0 s"),
    "tf negative": ({"time.tf": "-4.0"}, (), (), "[time].tf", "-4.0", "> 0 s"),
    "tf fastest": (
        {"time.tf": '"fastest"'},
        (),
        (),
        "[time].tf",
        "'fastest'",
        '"min"',
    ),
    "missing tf": ({"time.tf": None}, (), (), "[time].tf", "None", "required"),
    "steps 1": ({"time.steps": "1"}, (), (), "[time].steps", "1", ">= 2"),
    "steps float": ({"time.steps": "2.5"}, (), (), "[time].steps", "2.5", "integer"),
    "steps string": (
        {"time.steps": '"50"'},
        (),
        (),
        "[time].steps",
        "'50'",
        "integer",
    ),
    "room lower > upper": (
        {"room.lower": "[3.0, -2.5, 0.0]"},
        (),
        (),
        "[room].lower",
        "[3.0, -2.5, 0.0]",
        "upper",
    ),
    "start outside": (
        {"start.position": "[-1.0, -1.0, 5.0]"},
        (),
        (),
        "[start].position",
        "[-1.0, -1.0, 5.0]",
        "inside the room",
    ),
    "final outside": (
        {"final.position": "[9.0, 1.0, 2.0]"},
        (),
        (),
        "[final].position",
        "[9.0, 1.0, 2.0]",
        "inside the room",
    ),
    "waypoint after tf": (
        {},
        (_wp(time="5.0"),),
        (),
        "[[waypoints]][0].time",
        "5.0",
        "[0, tf = 4.0]",
    ),
    "waypoint before 0": (
        {},
        (_wp(time="-1.0"),),
        (),
        "[[waypoints]][0].time",
        "-1.0",
        "[0, tf = 4.0]",
    ),
    "waypoint all free": (
        {},
        (_wp(position='["free", "free", "free"]'),),
        (),
        "[[waypoints]][0].position",
        "'free'",
        "fixed component",
    ),
    "second waypoint outside": (
        {},
        (WP, _wp(position='[0.0, "free", 4.0]')),
        (),
        "[[waypoints]][1].position",
        "4.0",
        "inside the room",
    ),
    "corridor end < start": (
        {},
        (),
        (_corr(start="2.0", end="1.0"),),
        "[[corridors]][0].end",
        "1.0",
        "start",
    ),
    "corridor end > tf": (
        {},
        (),
        (_corr(end="5.0"),),
        "[[corridors]][0].end",
        "5.0",
        "tf = 4.0",
    ),
    "corridor lower > upper": (
        {},
        (),
        (CORR, _corr(lower='[3.0, -2.0, "free"]')),
        "[[corridors]][1].lower",
        "3.0",
        "upper",
    ),
    "corridor 2-vector": (
        {},
        (),
        (_corr(upper="[2.0, -0.6]"),),
        "[[corridors]][0].upper",
        "[2.0, -0.6]",
        '"free"',
    ),
    "min tf without reference": (
        {"time.tf": '"min"'},
        (WP,),
        (),
        "[time].reference_tf",
        "None",
        "required",
    ),
}


@pytest.mark.parametrize("case", BAD.values(), ids=BAD.keys())
def test_bad_mission_file(tmp_path, case):
    over, waypoints, corridors, key, value, word = case
    path = _write(tmp_path, _toml(over, waypoints, corridors))
    err = _error(path)
    message = str(err)
    assert err.key == key
    assert err.source == str(path)
    assert message.startswith(f"{path}: {key} = ")
    assert value in message
    assert word in message.split(": expected ", 1)[1]


def test_base_file_is_valid(tmp_path):
    path = _write(tmp_path, _toml(waypoints=(WP,), corridors=(CORR,)))
    m = load_mission(path)
    assert m.name == "m"  # no name: the file's stem
    assert m.tf == 4.0 and m.steps == 50 and m.time_mode is TimeMode.FIXED


def test_invalid_toml(tmp_path):
    path = _write(tmp_path, "[vehicle]\nmass = = 1\n")
    err = _error(path)
    assert err.key == "(file)"
    assert str(path) in str(err) and "line 2" in str(err)
    assert "valid TOML" in str(err)


@pytest.mark.parametrize("load", [resolve_mission, load_mission])
@pytest.mark.parametrize("name", ["no_such_mission", "table_4_9.toml"])
def test_unknown_mission_lists_shipped(load, name):
    with pytest.raises(MissionError) as info:
        load(name)
    assert info.value.key == "mission"
    assert name in str(info.value) and "shipped mission" in str(info.value)
    assert all(s in str(info.value) for s in SHIPPED)


def test_missing_path_is_not_replaced_by_shipped(tmp_path):
    # A mistyped path must not silently load the shipped mission of its stem.
    path = tmp_path / "table_4_2.toml"
    with pytest.raises(MissionError) as info:
        resolve_mission(path)
    assert str(path) in str(info.value)


def test_directory_is_a_mission_error(tmp_path):
    path = tmp_path / "dir.toml"
    path.mkdir()
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert str(path) in str(info.value)


def test_bad_reference_tf_names_reference_tf(tmp_path):
    over = {"time.tf": '"min"', "time.reference_tf": "-1.0"}
    err = _error(_write(tmp_path, _toml(over, (WP,))))
    assert err.key == "[time].reference_tf"
    assert "-1.0" in str(err) and "> 0 s" in str(err)


def test_mission_from_dict_error_has_no_source():
    with pytest.raises(MissionError) as info:
        mission_from_dict({"vehicle": {}})
    assert info.value.source == "" and str(info.value).startswith("[")


def test_shipped_missions():
    assert shipped_missions() == sorted([*SHIPPED, "box_obstacle", "swap4"])


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_mission_loads(name):
    m = load_mission(name)
    assert isinstance(m, Mission) and m.name == name
    assert m.time_mode is TimeMode.FIXED and m.steps >= 2


@pytest.mark.parametrize("name", SHIPPED)
def test_by_name_equals_by_path(name):
    path = resolve_mission(name)
    assert path.is_file() and path.name == f"{name}.toml"
    assert _same(load_mission(name), load_mission(path))
    assert _same(load_mission(f"{name}.toml"), load_mission(str(path)))


def test_free_becomes_nan_and_inf(tmp_path):
    m = load_mission("table_4_1")
    assert np.isnan(m.waypoints[0].position[2])
    assert list(m.waypoints[0].position[:2]) == [20.0, 10.0]
    assert m.corridors[0].lower[2] == -math.inf
    assert m.corridors[1].upper[0] == math.inf
    over = {"room.lower": '["free", -2.5, 0.0]', "room.upper": '[2.5, 2.5, "free"]'}
    room = load_mission(_write(tmp_path, _toml(over)))
    assert room.room_lower[0] == -math.inf and room.room_upper[2] == math.inf


@pytest.mark.parametrize(
    ("text", "mode"), [('"min"', TimeMode.MIN_TIME), ('"min_fuel"', TimeMode.MIN_FUEL)]
)
def test_free_tf_uses_reference_tf(tmp_path, text, mode):
    over = {"time.tf": text, "time.reference_tf": "8.0"}
    m = load_mission(_write(tmp_path, _toml(over, (_wp(time="6.0"),))))
    assert m.time_mode is mode and m.tf == 8.0
    assert m.waypoints[0].time == 6.0


def test_free_tf_without_timed_constraints(tmp_path):
    m = load_mission(_write(tmp_path, _toml({"time.tf": '"min"'})))
    assert m.time_mode is TimeMode.MIN_TIME and m.tf > 0


def test_with_tf_scales_timed_constraints():
    m = load_mission("table_4_1")  # tf = 20 s
    slow = m.with_tf(40.0)
    assert slow.tf == 40.0 and slow.dt == pytest.approx(40.0 / m.steps, rel=1e-15)
    assert [w.time for w in slow.waypoints] == [16.0, 24.0]
    assert [(c.start, c.end) for c in slow.corridors] == [
        (0.0, 8.0),
        (8.0, 32.0),
        (32.0, 40.0),
    ]
    assert [w.time for w in m.waypoints] == [8.0, 12.0]  # unchanged
    assert _same(slow.with_tf(20.0), m)


def test_arrays_are_read_only():
    m = load_mission("table_4_1")
    arrays = [m.room_lower, m.start_position, m.final_velocity, m.gravity]
    arrays += [m.waypoints[0].position, m.corridors[0].lower, m.corridors[0].upper]
    for a in arrays:
        with pytest.raises(ValueError):
            a[0] = 1.0


def test_mission_is_frozen():
    m = load_mission("table_4_2")
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.tf = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.vehicle.mass = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.waypoints[0].time = 1.0


def test_non_utf8_file_is_a_mission_error(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(_toml().replace("[room]", "# caf\xe9\n[room]").encode("latin-1"))
    err = _error(path)
    assert err.key == "(file)" and err.source == str(path)
    assert "UTF-8" in err.expected


def test_second_waypoint_error_names_its_index(tmp_path):
    waypoints = (WP, _wp(time='"soon"'))
    err = _error(_write(tmp_path, _toml(waypoints=waypoints)))
    assert str(err) == (
        f"{tmp_path / 'm.toml'}: [[waypoints]][1].time = 'soon': expected a number"
    )


# --- the shared reader (protocol.config_file) ---------------------------------


def test_reader_names_keys_as_toml_does():
    root = TableReader(
        {"a": {"b": {"c": "x"}}, "w": [{"t": 1}, {"t": "y"}]}, source="f.toml"
    )
    with pytest.raises(
        InputError, match=r"^f.toml: \[a.b\].c = 'x': expected a number$"
    ):
        root.table("a").table("b").number("c")
    with pytest.raises(InputError, match=r"^f.toml: \[\[w\]\]\[1\].t = 'y'"):
        [t.number("t") for t in root.tables("w")]
    with pytest.raises(InputError, match=r"^f.toml: \[a\].z = None: expected a value"):
        root.table("a").value("z")
    with pytest.raises(InputError, match=r"^f.toml: \[q\] = None: .*required"):
        root.table("q")
    with pytest.raises(InputError, match=r"a known key of the top level: a, w$"):
        TableReader({"a": 1, "typo": 2}).allow("a", "w")


@pytest.mark.parametrize(
    ("value", "kwargs", "expected"),
    [
        ("1", {}, "a number"),
        (True, {}, "a number"),
        (math.inf, {}, "a finite number"),
        (0, {"positive": True}, "a number > 0"),
        (-1, {"low": 0, "unit": "N"}, "a number >= 0 N"),
        (2.0, {"low": 0, "high": 1}, "a number in [0, 1]"),
    ],
)
def test_reader_number_checks(value, kwargs, expected):
    with pytest.raises(InputError) as info:
        TableReader({"k": value}).number("k", **kwargs)
    assert info.value.expected == expected and info.value.value == value


def test_reader_integers_and_vectors():
    t = TableReader({"n": 0, "v": [1, "free", 3], "w": [1, 2]})
    assert t.numbers("v", 3, free=math.inf) == (1.0, math.inf, 3.0)
    with pytest.raises(InputError, match="an integer >= 1"):
        t.integer("n", low=1)
    with pytest.raises(InputError, match=r"an integer in \[1, 9\]"):
        t.integer("n", low=1, high=9)
    with pytest.raises(InputError, match=r"\[1, 'free', 3\]: expected a list of 3"):
        t.numbers("v", 3)
    with pytest.raises(InputError, match='a list of 3 numbers or "free"'):
        t.numbers("w", 3, free=math.nan)
    assert t.number("missing", default=math.inf) == math.inf


def test_errors_share_one_base_and_argument_order():
    err = MissionError("[vehicle].mass", -1.0, "> 0 kg").with_source("m.toml")
    assert isinstance(err, MissionError) and isinstance(err, ConfigInputError)
    assert InputError is ConfigInputError
    assert str(err) == "m.toml: [vehicle].mass = -1.0: expected > 0 kg"
