"""Swarm files: the TOML format, read into a validated `Swarm`.

The format (``docs/swarms.md`` and ``offboard/mission/shipped/swap4.toml``)::

    name = "swap4"                 # optional label
    min_separation = 0.45          # m, between any two vehicle centres
    [vehicle]  [time]  [room]      # shared, as in a mission file
    [[obstacles]]                  # shared, as in a mission file
    [[vehicles]]
    name = "cf1"
    start = [x, y, z]              # m; start_velocity = [...] optional (rest)
    final = [x, y, z]              # m; final_velocity = [...] optional (rest)
    [[vehicles.waypoints]]         # optional, as [[waypoints]] of a mission

A file is a swarm file when it has a ``[[vehicles]]`` table (`is_swarm_file`).
Errors name the file, the key (``[[vehicles]][2].start``), the value and
what was expected.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from offboard.mission import limits
from offboard.mission.file import (
    mission_from_dict,
    obstacles_from_tables,
    read_mission_toml,
    resolve_mission,
)
from offboard.mission.model import Mission, MissionError
from offboard.mission.swarm import Swarm
from protocol.config_file import TableReader, is_finite_number

_TOP_KEYS = ("name", "description", "min_separation", "vehicle", "time", "room")
_TOP_KEYS += ("obstacles", "vehicles")
_VEHICLE_KEYS = ("name", "start", "start_velocity", "final", "final_velocity")
_VEHICLE_KEYS += ("waypoints",)
_OWN_KEYS = {"[start]": "start", "[final]": "final", "[[waypoints]]": "waypoints"}


def is_swarm_file(path_or_name: str | Path) -> bool:
    """True when the file (or shipped mission) has a ``[[vehicles]]`` table."""
    try:
        return "vehicles" in read_mission_toml(resolve_mission(path_or_name))
    except MissionError:
        return False


def load_swarm(path_or_name: str | Path) -> Swarm:
    """Read and validate a swarm file (or a shipped one by name)."""
    path = resolve_mission(path_or_name)
    doc = read_mission_toml(path)
    try:
        return swarm_from_dict(doc, default_name=path.stem)
    except MissionError as exc:
        raise exc.with_source(str(path)) from None


def swarm_from_dict(doc: dict[str, Any], default_name: str = "swarm") -> Swarm:
    """Build a `Swarm` from parsed TOML, checking keys and types.

    Errors carry no source; `load_swarm` adds the file.
    """
    root = TableReader(doc, error=MissionError)
    root.allow(*_TOP_KEYS)
    name = str(root.get("name", default_name))
    separation = root.get("min_separation")
    if not is_finite_number(separation) or separation <= 0:
        root.fail("min_separation", separation, "a distance > 0 m")
    vehicles = root.tables(
        "vehicles", non_empty=True, max_count=limits.MAX_VEHICLES, why=limits.WHY
    )
    shared = obstacles_from_tables(
        root.tables("obstacles", max_count=limits.MAX_OBSTACLES, why=limits.WHY)
    )
    missions, names = [], []
    for i, v in enumerate(vehicles):
        vname = str(v.get("name", f"vehicle{i + 1}"))
        mission = _vehicle_mission(doc, i, v, f"{name}/{vname}")
        try:
            mission = dataclasses.replace(mission, obstacles=shared)
        except MissionError as exc:
            raise _own(exc, i) from None
        missions.append(mission)
        names.append(vname)
    return Swarm(name, tuple(missions), tuple(names), float(separation))


def _vehicle_mission(doc: dict[str, Any], i: int, v: TableReader, name: str) -> Mission:
    """The mission of vehicle ``i``: the shared sections, its own ends and waypoints.

    Errors in its own keys are named ``[[vehicles]][i]...`` (`_own`).
    """
    v.allow(*_VEHICLE_KEYS)
    for key in ("start", "final"):
        if key not in v:
            v.fail(key, None, "a position [x, y, z] in m")
    own, rest = v.data, [0.0, 0.0, 0.0]
    mission_doc = {
        key: doc[key] for key in ("vehicle", "time", "room") if key in doc
    } | {
        "name": name,
        "start": {
            "position": own["start"],
            "velocity": own.get("start_velocity", rest),
        },
        "final": {
            "position": own["final"],
            "velocity": own.get("final_velocity", rest),
        },
    }
    if "waypoints" in own:
        mission_doc["waypoints"] = own["waypoints"]
    try:
        return mission_from_dict(mission_doc)
    except MissionError as exc:
        raise _own(exc, i) from None


def _own(exc: MissionError, i: int) -> MissionError:
    """Attribute a per-vehicle error to ``[[vehicles]][i]``; shared ones stay."""
    key = exc.key
    for prefix, own in _OWN_KEYS.items():
        if key.startswith(prefix):
            rest = key[len(prefix) :]
            if own != "waypoints":
                rest = {".position": "", ".velocity": "_velocity"}.get(rest, rest)
            key = f"[[vehicles]][{i}].{own}{rest}"
            break
    return MissionError(key, exc.value, exc.expected, exc.source)
