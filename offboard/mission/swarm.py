"""Swarms: several vehicles sharing one room, one clock and a minimum separation.

A swarm is one `Mission` per vehicle. Every member shares the room, the
obstacles, the vehicle limits' frame and the time grid (same tf and N), so
node k is the same instant for every vehicle and the pairwise separation
can be constrained node by node (`offboard.planning.nonconvex.swarm`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from offboard.mission import limits
from offboard.mission.model import Mission, MissionError


@dataclass(frozen=True, eq=False)
class Swarm:
    """M vehicles planned together.

    Attributes:
        name: label for summaries.
        missions: one mission per vehicle (same room, obstacles, tf, N).
        vehicle_names: one unique name per vehicle, same order.
        min_separation_m: required distance between any two vehicle
            centres at every time, m.
    """

    name: str
    missions: tuple[Mission, ...]
    vehicle_names: tuple[str, ...]
    min_separation_m: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "missions", tuple(self.missions))
        object.__setattr__(self, "vehicle_names", tuple(self.vehicle_names))
        validate_swarm(self)

    @property
    def size(self) -> int:
        """Number of vehicles M."""
        return len(self.missions)


def _same_shape(x: object, y: object) -> bool:
    if type(x) is not type(y):
        return False
    return all(np.array_equal(vars(x)[k], vars(y)[k]) for k in vars(x))


def _same(a: Mission, b: Mission) -> str | None:
    """The first shared setting in which ``b`` differs from ``a``, or None."""
    if (a.tf, a.steps, a.time_mode) != (b.tf, b.steps, b.time_mode):
        return "[time]"
    for key in ("room_lower", "room_upper", "gravity"):
        if not np.array_equal(getattr(a, key), getattr(b, key)):
            return "[room]" if key.startswith("room") else "gravity"
    if len(a.obstacles) != len(b.obstacles) or not all(
        _same_shape(x, y) for x, y in zip(a.obstacles, b.obstacles, strict=True)
    ):
        return "[[obstacles]]"
    return None


def validate_swarm(s: Swarm) -> None:
    """Raise `MissionError` on the first inconsistency of ``s``."""
    if not s.missions:
        raise MissionError("[[vehicles]]", [], "at least one vehicle")
    if s.size > limits.MAX_VEHICLES:
        raise MissionError(
            "[[vehicles]]",
            s.size,
            f"at most {limits.MAX_VEHICLES} vehicles {limits.WHY}",
        )
    if len(s.vehicle_names) != len(s.missions):
        raise MissionError(
            "vehicle_names", list(s.vehicle_names), f"{len(s.missions)} names"
        )
    seen: set[str] = set()
    for i, name in enumerate(s.vehicle_names):
        if name in seen:
            raise MissionError(f"[[vehicles]][{i}].name", name, "a unique name")
        seen.add(name)
    d = s.min_separation_m
    if not (isinstance(d, int | float) and math.isfinite(d) and d > 0):
        raise MissionError("min_separation", d, "a distance > 0 m")
    first = s.missions[0]
    for i, m in enumerate(s.missions[1:], start=1):
        differs = _same(first, m)
        if differs:
            raise MissionError(
                f"[[vehicles]][{i}]", s.vehicle_names[i], f"the shared {differs}"
            )
    for end in ("start", "final"):
        for i, j in itertools.combinations(range(s.size), 2):
            pi = getattr(s.missions[i], f"{end}_position")
            pj = getattr(s.missions[j], f"{end}_position")
            gap = float(np.linalg.norm(pi - pj))
            if gap < d:
                raise MissionError(
                    f"[[vehicles]][{j}].{end}",
                    pj.tolist(),
                    f"at least min_separation = {d} m from "
                    f"[[vehicles]][{i}] '{s.vehicle_names[i]}' at {pi.tolist()} "
                    f"(it is {gap:.3f} m)",
                )
