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
import math
from pathlib import Path
from typing import Any

from offboard.mission.file import (
    mission_from_dict,
    obstacles_from_list,
    read_toml,
    resolve_mission,
)
from offboard.mission.model import MissionError
from offboard.mission.swarm import Swarm

_TOP_KEYS = {"name", "description", "min_separation", "vehicle", "time", "room"}
_TOP_KEYS |= {"obstacles", "vehicles"}
_VEHICLE_KEYS = {"name", "start", "start_velocity", "final", "final_velocity"}
_VEHICLE_KEYS |= {"waypoints"}
_OWN_KEYS = {"[start]": "start", "[final]": "final", "[[waypoints]]": "waypoints"}


def is_swarm_file(path_or_name: str | Path) -> bool:
    """True when the file (or shipped mission) has a ``[[vehicles]]`` table."""
    try:
        return "vehicles" in read_toml(resolve_mission(path_or_name))
    except MissionError:
        return False


def load_swarm(path_or_name: str | Path) -> Swarm:
    """Read and validate a swarm file (or a shipped one by name)."""
    path = resolve_mission(path_or_name)
    doc = read_toml(path)
    try:
        return swarm_from_dict(doc, default_name=path.stem)
    except MissionError as exc:
        raise exc.with_source(str(path)) from None


def swarm_from_dict(doc: dict[str, Any], default_name: str = "swarm") -> Swarm:
    """Build a `Swarm` from parsed TOML, checking keys and types."""
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise MissionError(
            unknown[0], doc[unknown[0]], f"a known key: {', '.join(sorted(_TOP_KEYS))}"
        )
    name = str(doc.get("name", default_name))
    separation = doc.get("min_separation")
    if (
        isinstance(separation, bool)
        or not isinstance(separation, int | float)
        or not math.isfinite(separation)
        or separation <= 0
    ):
        raise MissionError("min_separation", separation, "a distance > 0 m")
    vehicles = doc.get("vehicles")
    if (
        not isinstance(vehicles, list)
        or not vehicles
        or not all(isinstance(v, dict) for v in vehicles)
    ):
        raise MissionError("[[vehicles]]", vehicles, "a non-empty array of tables")
    obstacles = doc.get("obstacles", [])
    if not isinstance(obstacles, list) or not all(
        isinstance(o, dict) for o in obstacles
    ):
        raise MissionError("[[obstacles]]", obstacles, "an array of tables")
    shared = obstacles_from_list(obstacles)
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


def _vehicle_mission(doc: dict[str, Any], i: int, v: dict[str, Any], name: str):
    where = f"[[vehicles]][{i}]"
    unknown = sorted(set(v) - _VEHICLE_KEYS)
    if unknown:
        raise MissionError(
            f"{where}.{unknown[0]}",
            v[unknown[0]],
            f"a known key of {where}: {', '.join(sorted(_VEHICLE_KEYS))}",
        )
    for key in ("start", "final"):
        if key not in v:
            raise MissionError(f"{where}.{key}", None, "a position [x, y, z] in m")
    rest = [0.0, 0.0, 0.0]
    mission_doc = {
        key: doc[key] for key in ("vehicle", "time", "room") if key in doc
    } | {
        "name": name,
        "start": {"position": v["start"], "velocity": v.get("start_velocity", rest)},
        "final": {"position": v["final"], "velocity": v.get("final_velocity", rest)},
    }
    if "waypoints" in v:
        mission_doc["waypoints"] = v["waypoints"]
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
