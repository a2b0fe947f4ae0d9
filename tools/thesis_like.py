"""Seeded thesis-like missions: random, feasible as written, for any vehicle file.

    thesis_like_mission(rng_seed, profile, folder)
        -> folder/thesis_like_<seed>_<profile>.toml

The kind of mission a new user flies in the thesis lab (issue 14): start and
goal at rest anywhere in the thesis room (the ``[room]`` of the shipped
``table_4_2``, 5 x 5 x 3 m), one or two waypoints, a fixed ``tf`` in
[3.5, 6] s, 50 steps, the thesis' 45 deg tilt cone, no jerk limit and no
obstacle. The ``[vehicle]`` is ``profile = NAME`` (the shipped vehicle file
of that profile, ``offboard/vehicle/shipped/NAME.toml``, gives the mass and
thrust limits, as `crtp_harness.mission_for` adapts a shipped mission).

Points are drawn inside the room less `WALL_M` from its walls and between
`Z_RANGE_M` in height (where a take-off below the start and the tracking
have room). Waypoints sit at evenly spread fractions of tf (jittered), near
the straight line from start to goal (within `DETOUR_M`), so that most
draws are reachable in the time given. A draw that ``offboard plan``
would not solve (infeasible, or solver trouble) is discarded and the next
one from the same random stream taken, so the file written is feasible as
written (with the flight's margins it may not be: `offboard fly` says so).
The stream depends on ``rng_seed`` alone: both profiles start from the same
first draw and differ only where one vehicle cannot fly a draw the other
can. Imported as ``thesis_like`` (``tools/`` is on pytest's pythonpath);
starts no process.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.mission.file import load_mission
from offboard.planning import PlanningError, plan

ROOM_LOWER_M = (-2.5, -2.5, 0.0)
ROOM_UPPER_M = (2.5, 2.5, 3.0)
"""The thesis room (``table_4_2``'s ``[room]``), world frame, m."""
WALL_M = 0.5
"""Start, goal and waypoints stay this far inside the room's walls, m."""
Z_RANGE_M = (0.5, 2.5)
"""Heights of start, goal and waypoints, m."""
TF_RANGE_S = (3.5, 6.0)
"""Final time, s (fixed)."""
STEPS = 50
"""Zero-order-hold intervals, as the thesis missions."""
TILT_MAX_DEG = 45.0
DETOUR_M = 0.8
"""How far a waypoint may lie from the start-goal line, per axis, m."""
MAX_DRAWS = 200
"""Draws tried before giving up (none has come near on either profile)."""


@dataclass(frozen=True)
class Draw:
    """One candidate: positions in the world frame (m), times in s."""

    tf: float
    start: np.ndarray
    goal: np.ndarray
    waypoint_times: tuple[float, ...]
    waypoints: tuple[np.ndarray, ...]


def thesis_like_mission(rng_seed: int, profile: str, folder: Path) -> Path:
    """Write a feasible thesis-like mission for ``profile``; its path.

    Args:
        rng_seed: the random stream (same seed, same file).
        profile: a vehicle file name (``cf1-2014``, ``cf21``).
        folder: where ``thesis_like_<seed>_<profile>.toml`` is written.

    Raises:
        RuntimeError: no feasible draw in `MAX_DRAWS` (not seen).
    """
    rng = np.random.default_rng(rng_seed)
    path = Path(folder) / f"thesis_like_{rng_seed}_{profile}.toml"
    for _ in range(MAX_DRAWS):
        path.write_text(mission_text(draw(rng), profile, f"thesis_like_{rng_seed}"))
        if plans(path):
            return path
    path.unlink()
    raise RuntimeError(f"no feasible thesis-like draw for seed {rng_seed}, {profile}")


def draw(rng: np.random.Generator) -> Draw:
    """One candidate mission from ``rng`` (not yet checked)."""
    start, goal = _point(rng), _point(rng)
    count = int(rng.integers(1, 3))
    tf = round(float(rng.uniform(*TF_RANGE_S)), 2)
    fractions = [(i + 1) / (count + 1) + rng.uniform(-0.08, 0.08) for i in range(count)]
    lo, hi = _box()
    points = []
    for f in fractions:
        on_line = start + f * (goal - start)
        p = on_line + rng.uniform(-DETOUR_M, DETOUR_M, 3)
        points.append(np.round(np.clip(p, lo, hi), 2))
    times = tuple(round(f * tf, 2) for f in fractions)
    return Draw(tf, start, goal, times, tuple(points))


def mission_text(d: Draw, profile: str, name: str) -> str:
    """The mission file of draw ``d`` flown by vehicle file ``profile``."""
    lines = [
        "# A seeded thesis-like mission (tools/thesis_like.py).",
        f'name = "{name}"',
        f'description = "thesis-like: {len(d.waypoints)} waypoint(s), tf {d.tf} s"',
        "",
        "[vehicle]",
        f'profile = "{profile}"',
        f"tilt_max_deg = {TILT_MAX_DEG}",
        "",
        "[time]",
        f"tf = {d.tf}",
        f"steps = {STEPS}",
        "",
        "[room]",
        f"lower = {_vec(ROOM_LOWER_M)}",
        f"upper = {_vec(ROOM_UPPER_M)}",
        "",
        "[start]",
        f"position = {_vec(d.start)}",
        "velocity = [0.0, 0.0, 0.0]",
        "",
        "[final]",
        f"position = {_vec(d.goal)}",
        "velocity = [0.0, 0.0, 0.0]",
    ]
    for i, (t, p) in enumerate(zip(d.waypoint_times, d.waypoints, strict=True)):
        lines += ["", "[[waypoints]]", f'name = "waypoint {i + 1}"',
                  f"time = {t}", f"position = {_vec(p)}"]  # fmt: skip
    return "\n".join(lines) + "\n"


def plans(path: Path) -> bool:
    """Whether ``offboard plan PATH`` solves the mission (optimal)."""
    try:
        plan(load_mission(path), diagnose=False)
    except PlanningError:
        return False
    return True


def _box() -> tuple[np.ndarray, np.ndarray]:
    """Where points are drawn: the room less the walls, `Z_RANGE_M` high."""
    lo = np.array([ROOM_LOWER_M[0] + WALL_M, ROOM_LOWER_M[1] + WALL_M, Z_RANGE_M[0]])
    hi = np.array([ROOM_UPPER_M[0] - WALL_M, ROOM_UPPER_M[1] - WALL_M, Z_RANGE_M[1]])
    return lo, hi


def _point(rng: np.random.Generator) -> np.ndarray:
    lo, hi = _box()
    return np.round(rng.uniform(lo, hi), 2)


def _vec(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"
