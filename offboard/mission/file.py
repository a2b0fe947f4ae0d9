"""Mission files: the TOML format, read into a validated `Mission`.

The format (``docs/missions.md`` and the shipped ``offboard/mission/shipped``)::

    name = "table_4_2"             # optional label
    [vehicle]  mass (kg), thrust_min (N), thrust_max (N), tilt_max_deg,
               jerk_max (m/s^3, optional)
    [time]     tf (s, or "min" / "min_fuel"), steps, reference_tf (s)
    [room]     lower, upper         # 3 numbers or "free"
    [start]    position, velocity
    [final]    position, velocity
    [[waypoints]]  time, position   # "free" leaves a component open
    [[corridors]]  start, end, lower, upper
    [[obstacles]]  kind = "box", lo, hi  |  kind = "cylinder", center, radius, z

Every error names the file, the key, the value and what was expected.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from offboard.mission.model import (
    Corridor,
    Mission,
    MissionError,
    TimeMode,
    VehicleLimits,
    Waypoint,
)
from offboard.mission.obstacles import Box, Cylinder
from offboard.shipped import find_file, shipped_names

_KEYS: dict[str, set[str]] = {
    "": {"name", "description", "vehicle", "time", "room", "start", "final"}
    | {"waypoints", "corridors", "obstacles"},
    "vehicle": {"mass", "thrust_min", "thrust_max", "tilt_max_deg", "jerk_max"},
    "time": {"tf", "steps", "reference_tf"},
    "room": {"lower", "upper"},
    "start": {"position", "velocity"},
    "final": {"position", "velocity"},
    "waypoints": {"time", "position", "name"},
    "corridors": {"start", "end", "lower", "upper", "name"},
    "box": {"kind", "lo", "hi", "name"},
    "cylinder": {"kind", "center", "radius", "z", "name"},
}
_REQUIRED_SECTIONS = ("vehicle", "time", "room", "start", "final")


def shipped_missions() -> list[str]:
    """Names of the missions that ship with the package."""
    return shipped_names("mission/shipped")


def resolve_mission(name_or_path: str | Path) -> Path:
    """A path as given, or the shipped mission of that name."""
    path = Path(name_or_path)
    if path.exists():  # a directory too: reading it gives the clear error
        return path
    found = find_file(name_or_path, "mission/shipped")
    if found is not None:
        return found
    raise MissionError(
        "mission",
        str(name_or_path),
        f"an existing file or a shipped mission: {', '.join(shipped_missions())}",
    )


def read_toml(path: Path) -> dict[str, Any]:
    """The parsed TOML document at ``path`` (a mission or a swarm file).

    Raises:
        MissionError: the file cannot be read or is not valid TOML.
    """
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise MissionError(
            "(file)", exc.strerror, "a readable file", str(path)
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise MissionError("(file)", str(exc), "valid TOML", str(path)) from None


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission file (or a shipped mission by name)."""
    path = resolve_mission(path)
    doc = read_toml(path)
    try:
        return mission_from_dict(doc, default_name=path.stem)
    except MissionError as exc:
        raise exc.with_source(str(path)) from None


def mission_from_dict(doc: dict[str, Any], default_name: str = "mission") -> Mission:
    """Build a `Mission` from parsed TOML, checking keys and types."""
    _check_keys("", doc)
    for section in _REQUIRED_SECTIONS:
        _table(doc, section)
    tf, mode = _time(doc["time"], timed="waypoints" in doc or "corridors" in doc)
    return Mission(
        name=str(doc.get("name", default_name)),
        vehicle=_vehicle(doc["vehicle"]),
        tf=tf,
        time_mode=mode,
        steps=_integer(doc["time"], "[time]", "steps"),
        room_lower=_vector(doc["room"], "[room]", "lower", free=-math.inf),
        room_upper=_vector(doc["room"], "[room]", "upper", free=math.inf),
        start_position=_vector(doc["start"], "[start]", "position"),
        start_velocity=_vector(doc["start"], "[start]", "velocity"),
        final_position=_vector(doc["final"], "[final]", "position"),
        final_velocity=_vector(doc["final"], "[final]", "velocity"),
        waypoints=tuple(
            _waypoint(i, w) for i, w in enumerate(_array(doc, "waypoints"))
        ),
        corridors=tuple(
            _corridor(i, c) for i, c in enumerate(_array(doc, "corridors"))
        ),
        obstacles=obstacles_from_list(_array(doc, "obstacles")),
    )


def obstacles_from_list(tables: list[dict[str, Any]]) -> tuple[Box | Cylinder, ...]:
    """The ``[[obstacles]]`` tables as shapes, checking keys and values."""
    return tuple(_obstacle(i, t) for i, t in enumerate(tables))


def _obstacle(i: int, t: dict[str, Any]) -> Box | Cylinder:
    where = f"[[obstacles]][{i}]"
    kind = _required(t, where, "kind")
    if kind not in ("box", "cylinder"):
        raise MissionError(f"{where}.kind", kind, '"box" or "cylinder"')
    _check_keys(kind, t, where)
    if kind == "box":
        lo, hi = _vector(t, where, "lo"), _vector(t, where, "hi")
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            raise MissionError(f"{where}.hi", hi, f"> lo = {lo} in every component")
        return Box(lo, hi)
    center = _required(t, where, "center")
    if (
        not isinstance(center, list)
        or len(center) != 2
        or not all(_is_finite_number(x) for x in center)
    ):
        raise MissionError(f"{where}.center", center, "a list of 2 numbers (x, y)")
    radius = _number(t, where, "radius")
    if radius <= 0:
        raise MissionError(f"{where}.radius", radius, "a radius > 0 m")
    z = _required(t, where, "z")
    if not isinstance(z, list) or len(z) != 2 or not all(map(_is_finite_number, z)):
        raise MissionError(f"{where}.z", z, "a list of 2 numbers [lo, hi] in m")
    if not z[0] < z[1]:
        raise MissionError(f"{where}.z", z, "lo < hi")
    return Cylinder(center, radius, float(z[0]), float(z[1]))


def _is_finite_number(x: object) -> bool:
    return not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x)


def _vehicle(t: dict[str, Any]) -> VehicleLimits:
    return VehicleLimits(
        mass=_number(t, "[vehicle]", "mass"),
        thrust_min=_number(t, "[vehicle]", "thrust_min"),
        thrust_max=_number(t, "[vehicle]", "thrust_max"),
        tilt_max=math.radians(_number(t, "[vehicle]", "tilt_max_deg")),
        jerk_max=_number(t, "[vehicle]", "jerk_max") if "jerk_max" in t else math.inf,
    )


def _time(t: dict[str, Any], timed: bool) -> tuple[float, TimeMode]:
    """The (reference) final time and how the final time is chosen.

    With tf = "min" or "min_fuel", waypoint and corridor times are seconds
    of ``reference_tf`` and scale with the final time found.
    """
    raw = t.get("tf")
    modes = {m.value: m for m in TimeMode if m is not TimeMode.FIXED}
    if isinstance(raw, str):
        if raw not in modes:
            raise MissionError("[time].tf", raw, 'a time in s, "min" or "min_fuel"')
        if "reference_tf" not in t and not timed:
            return 1.0, modes[raw]  # nothing is timed: any reference will do
        ref = _number(t, "[time]", "reference_tf")
        if ref <= 0:
            raise MissionError("[time].reference_tf", ref, "a time > 0 s")
        return ref, modes[raw]
    if "reference_tf" in t:
        raise MissionError(
            "[time].reference_tf",
            t["reference_tf"],
            'only with tf = "min" or "min_fuel"',
        )
    return _number(t, "[time]", "tf"), TimeMode.FIXED


def _waypoint(i: int, t: dict[str, Any]) -> Waypoint:
    where = f"[[waypoints]][{i}]"
    _check_keys("waypoints", t, where)
    return Waypoint(
        time=_number(t, where, "time"),
        position=_vector(t, where, "position", free=math.nan),
        name=str(t.get("name", f"waypoint[{i}]")),
    )


def _corridor(i: int, t: dict[str, Any]) -> Corridor:
    where = f"[[corridors]][{i}]"
    _check_keys("corridors", t, where)
    return Corridor(
        start=_number(t, where, "start"),
        end=_number(t, where, "end"),
        lower=_vector(t, where, "lower", free=-math.inf),
        upper=_vector(t, where, "upper", free=math.inf),
        name=str(t.get("name", f"corridor[{i}]")),
    )


def _table(doc: dict[str, Any], section: str) -> dict[str, Any]:
    if section not in doc:
        raise MissionError(f"[{section}]", None, "a section (it is required)")
    value = doc[section]
    if not isinstance(value, dict):
        raise MissionError(f"[{section}]", value, "a table")
    _check_keys(section, value)
    return value


def _array(doc: dict[str, Any], section: str) -> list[dict[str, Any]]:
    value = doc.get(section, [])
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise MissionError(f"[[{section}]]", value, "an array of tables")
    return value


def _check_keys(section: str, table: dict[str, Any], label: str = "") -> None:
    unknown = sorted(set(table) - _KEYS[section])
    if unknown:
        where = label or (f"[{section}]" if section else "top level")
        raise MissionError(
            f"{where}.{unknown[0]}" if section else unknown[0],
            table[unknown[0]],
            f"a known key of {where}: {', '.join(sorted(_KEYS[section]))}",
        )


def _required(t: dict[str, Any], where: str, key: str) -> Any:
    if key not in t:
        raise MissionError(f"{where}.{key}", None, "a value (the key is required)")
    return t[key]


def _number(t: dict[str, Any], where: str, key: str) -> float:
    value = _required(t, where, key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MissionError(f"{where}.{key}", value, "a number")
    if not math.isfinite(value):
        raise MissionError(f"{where}.{key}", value, "a finite number")
    return float(value)


def _integer(t: dict[str, Any], where: str, key: str) -> int:
    value = _required(t, where, key)
    if isinstance(value, bool) or not isinstance(value, int):
        raise MissionError(f"{where}.{key}", value, "an integer")
    return value


def _vector(
    t: dict[str, Any], where: str, key: str, free: float | None = None
) -> list[float]:
    """Three numbers; "free" is allowed (and becomes ``free``) if given."""
    value = _required(t, where, key)
    allowed = 'numbers or "free"' if free is not None else "numbers"
    if not isinstance(value, list) or len(value) != 3:
        raise MissionError(f"{where}.{key}", value, f"a list of 3 {allowed}")
    out = []
    for x in value:
        if x == "free" and free is not None:
            out.append(free)
        elif isinstance(x, bool) or not isinstance(x, int | float):
            raise MissionError(f"{where}.{key}", value, f"a list of 3 {allowed}")
        elif not math.isfinite(x):
            raise MissionError(f"{where}.{key}", value, f"finite {allowed}")
        else:
            out.append(float(x))
    return out
