"""Mission files: the TOML format, read into a validated `Mission`.

The format (``docs/missions.md`` and the shipped ``offboard/mission/shipped``)::

    name = "table_4_2"             # optional label
    [vehicle]  mass (kg), thrust_min (N), thrust_max (N), tilt_max_deg,
               jerk_max (m/s^3, optional); or profile = "NAME" (a vehicle
               file, `offboard.vehicle.file`) instead of the first three
    [time]     tf (s, or "min" / "min_fuel"), steps, reference_tf (s)
    [room]     lower, upper         # 3 numbers or "free"
    [start]    position, velocity
    [final]    position, velocity
    [[waypoints]]  time, position   # "free" leaves a component open
    [[corridors]]  start, end, lower, upper
    [[obstacles]]  kind = "box", lo, hi  |  kind = "cylinder", center, radius, z

Every error names the file, the key, the value and what was expected
(`protocol.config_file.TableReader` reads the tables). The file is read
within the size and nesting limits of `offboard.mission.limits`, and each
array's length is checked before any of its tables is read.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from offboard.mission import limits
from offboard.mission.model import (
    Corridor,
    Mission,
    MissionError,
    TimeMode,
    VehicleLimits,
    Waypoint,
    check_tf_limit,
)
from offboard.mission.obstacles import Box, Cylinder
from offboard.shipped import find_file, shipped_names
from offboard.vehicle.file import VehicleError, load_vehicle, resolve_vehicle
from protocol.config_file import TableReader, is_finite_number, read_toml

_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "vehicle", "time", "room", "start", "final")
    + ("waypoints", "corridors", "obstacles"),
    "vehicle": ("mass", "thrust_min", "thrust_max", "tilt_max_deg", "jerk_max")
    + ("profile",),
    "time": ("tf", "steps", "reference_tf"),
    "room": ("lower", "upper"),
    "start": ("position", "velocity"),
    "final": ("position", "velocity"),
    "waypoints": ("time", "position", "name"),
    "corridors": ("start", "end", "lower", "upper", "name"),
    "box": ("kind", "lo", "hi", "name"),
    "cylinder": ("kind", "center", "radius", "z", "name"),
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


def read_mission_toml(path: Path) -> dict[str, Any]:
    """The parsed mission or swarm file at ``path``, within the file limits.

    Raises:
        MissionError: unreadable, over `limits.MAX_FILE_BYTES`, nested deeper
            than `limits.MAX_NESTING`, or not TOML.
    """
    return read_toml(
        path,
        MissionError,
        max_bytes=limits.MAX_FILE_BYTES,
        max_depth=limits.MAX_NESTING,
    )


def load_mission(path: str | Path) -> Mission:
    """Read and validate a mission file (or a shipped mission by name)."""
    path = resolve_mission(path)
    doc = read_mission_toml(path)
    try:
        return mission_from_dict(doc, default_name=path.stem)
    except MissionError as exc:
        raise exc.with_source(str(path)) from None


def mission_from_dict(doc: dict[str, Any], default_name: str = "mission") -> Mission:
    """Build a `Mission` from parsed TOML, checking keys and types.

    Errors carry no source; `load_mission` adds the file.
    """
    root = TableReader(doc, error=MissionError)
    root.allow(*_KEYS[""])
    sections = {name: _section(root, name) for name in _REQUIRED_SECTIONS}
    room, start, final = sections["room"], sections["start"], sections["final"]
    tf, mode = _time(sections["time"], timed="waypoints" in doc or "corridors" in doc)
    return Mission(
        name=str(doc.get("name", default_name)),
        vehicle=_vehicle(sections["vehicle"]),
        tf=tf,
        time_mode=mode,
        steps=sections["time"].integer("steps"),  # its limit: `check_limits`
        room_lower=_vector(room, "lower", free=-math.inf),
        room_upper=_vector(room, "upper", free=math.inf),
        start_position=_vector(start, "position"),
        start_velocity=_vector(start, "velocity"),
        final_position=_vector(final, "position"),
        final_velocity=_vector(final, "velocity"),
        waypoints=tuple(
            _waypoint(i, w)
            for i, w in enumerate(
                root.tables("waypoints", max_count=limits.MAX_TABLES, why=limits.WHY)
            )
        ),
        corridors=tuple(
            _corridor(i, c)
            for i, c in enumerate(
                root.tables("corridors", max_count=limits.MAX_TABLES, why=limits.WHY)
            )
        ),
        obstacles=obstacles_from_tables(
            root.tables("obstacles", max_count=limits.MAX_OBSTACLES, why=limits.WHY)
        ),
    )


def obstacles_from_tables(tables: list[TableReader]) -> tuple[Box | Cylinder, ...]:
    """The ``[[obstacles]]`` tables as shapes, checking keys and values.

    Args:
        tables: The readers of ``[[obstacles]]`` (`TableReader.tables`).

    Returns:
        One box or cylinder per table, in file order.
    """
    return tuple(_obstacle(t) for t in tables)


def _section(root: TableReader, name: str) -> TableReader:
    """The required table ``[name]``, its keys checked."""
    table = root.table(name)
    table.allow(*_KEYS[name])
    return table


def _obstacle(t: TableReader) -> Box | Cylinder:
    """One obstacle table: a box (lo, hi) or a vertical cylinder, in m."""
    kind = t.value("kind")
    if kind not in ("box", "cylinder"):
        t.fail("kind", kind, '"box" or "cylinder"')
    t.allow(*_KEYS[kind])
    if kind == "box":
        lo, hi = _vector(t, "lo"), _vector(t, "hi")
        if not all(a < b for a, b in zip(lo, hi, strict=True)):
            t.fail("hi", hi, f"> lo = {lo} in every component")
        return Box(lo, hi)
    center = t.value("center")
    if not _is_pair(center):
        t.fail("center", center, "a list of 2 numbers (x, y)")
    radius = t.number("radius")
    if radius <= 0:
        t.fail("radius", radius, "a radius > 0 m")
    z = t.value("z")
    if not _is_pair(z):
        t.fail("z", z, "a list of 2 numbers [lo, hi] in m")
    if not z[0] < z[1]:
        t.fail("z", z, "lo < hi")
    return Cylinder(center, radius, float(z[0]), float(z[1]))


def _is_pair(value: object) -> bool:
    """Whether ``value`` is a list of 2 finite numbers."""
    return (
        isinstance(value, list)
        and len(value) == 2
        and all(is_finite_number(x) for x in value)
    )


def _vehicle(t: TableReader) -> VehicleLimits:
    """The ``[vehicle]`` limits (kg, N, deg read as rad, m/s^3).

    With ``profile = "NAME"`` the mass and thrust limits are the vehicle
    file's (`offboard.vehicle.file`) and must not be given as well.
    """
    tilt = math.radians(t.number("tilt_max_deg"))
    jerk = t.number("jerk_max", default=math.inf)
    if "profile" not in t:
        mass, low, high = (t.number(k) for k in _OWN_VEHICLE_KEYS)
        return VehicleLimits(mass, low, high, tilt, jerk)
    name = t.string("profile", non_empty=True)
    for key in _OWN_VEHICLE_KEYS:
        if key in t:
            t.fail(key, t.get(key), f"no value: profile = {name!r} gives it")
    try:
        resolve_vehicle(name)
    except VehicleError as exc:
        t.fail("profile", name, exc.expected)
    v = load_vehicle(name)  # its own errors name the vehicle file
    return VehicleLimits(v.mass_kg, v.thrust_min_n, v.thrust_max_n, tilt, jerk, name)


_OWN_VEHICLE_KEYS = ("mass", "thrust_min", "thrust_max")
"""What ``[vehicle].profile`` gives instead of the mission."""


def _time(t: TableReader, timed: bool) -> tuple[float, TimeMode]:
    """The (reference) final time and how the final time is chosen.

    With tf = "min" or "min_fuel", waypoint and corridor times are seconds
    of ``reference_tf`` and scale with the final time found.
    """
    raw = t.get("tf")
    modes = {m.value: m for m in TimeMode if m is not TimeMode.FIXED}
    if isinstance(raw, str):
        if raw not in modes:
            t.fail("tf", raw, 'a time in s, "min" or "min_fuel"')
        if "reference_tf" not in t and not timed:
            return 1.0, modes[raw]  # nothing is timed: any reference will do
        ref = t.number("reference_tf")
        if ref <= 0:
            t.fail("reference_tf", ref, "a time > 0 s")
        check_tf_limit(ref, t.name("reference_tf"))
        return ref, modes[raw]
    if "reference_tf" in t:
        t.fail(
            "reference_tf", t.get("reference_tf"), 'only with tf = "min" or "min_fuel"'
        )
    tf = t.number("tf")
    check_tf_limit(tf, t.name("tf"))
    return tf, TimeMode.FIXED


def _waypoint(i: int, t: TableReader) -> Waypoint:
    """The ``i``-th ``[[waypoints]]`` table (s, m; "free" components NaN)."""
    t.allow(*_KEYS["waypoints"])
    return Waypoint(
        time=t.number("time"),
        position=_vector(t, "position", free=math.nan),
        name=str(t.get("name", f"waypoint[{i}]")),
    )


def _corridor(i: int, t: TableReader) -> Corridor:
    """The ``i``-th ``[[corridors]]`` table (s, m; "free" bounds infinite)."""
    t.allow(*_KEYS["corridors"])
    return Corridor(
        start=t.number("start"),
        end=t.number("end"),
        lower=_vector(t, "lower", free=-math.inf),
        upper=_vector(t, "upper", free=math.inf),
        name=str(t.get("name", f"corridor[{i}]")),
    )


def _vector(t: TableReader, key: str, free: float | None = None) -> list[float]:
    """Three numbers, m or m/s; "free" is allowed (and becomes ``free``) if given."""
    return list(t.numbers(key, 3, free=free))
