"""What is left of a mission at switch time ``ts``, as a mission of its own.

Clocks: the *base* mission is on the mission clock (t = 0 when the mission
segment began, ``base.tf`` = the arrival time); the remaining mission is on
its own clock, t = 0 at ``ts``. World frame, SI units.

- **Start**: the given state (the splice state, `splice_start`), clipped
  into the room (a vehicle pushed slightly through a wall still gets a
  plan; the clip is reported), and the u flown just before it: with a
  thrust-rate limit the new plan's first u is within one step's change
  of it, as between any two nodes of one plan.
- **Final**: the mission's final state, or a given one (a moving target),
  clipped into the room (reported).
- **Waypoints**: those whose node on the new grid is 1 or later are kept,
  at ``time - ts``; one that would fall on node 0 (the start, which is not
  ours to choose) or earlier counts as passed.
- **Corridors**: windows shifted by ``-ts``; a window that has ended (only
  node 0 or earlier left) is passed; one that is open at ``ts`` holds from
  node 1 on (node 0 is the given start, not ours to constrain; a start
  outside the box that cannot be back in it by node 1 makes the replan
  infeasible, so it is rejected and the tracker brings the vehicle back).

Replanning from the exact planned state at a node time ``t_k`` of the plan
with ``N - k`` steps gives the same grid, so the optimum is the plan's own
tail (Bellman's principle of optimality; `tests/replanning/test_replanning.py`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Corridor, Mission, TimeMode, Waypoint
from offboard.planning import waypoint_node

MIN_STEPS = 3
"""Fewest ZOH intervals of a remaining mission."""


@dataclass(frozen=True)
class Remaining:
    """A remaining mission and what was dropped or clipped to build it.

    Attributes:
        mission: the remaining mission, t = 0 at the switch time.
        switch_t: the switch time on the mission clock, s.
        waypoints_passed: waypoints dropped (behind the start).
        corridors_passed: corridors whose window had ended.
        start_clipped: the start position was moved into the room.
        final_clipped: the final position was moved into the room.
        final_outside_m: how far outside the room the final position was
            before the clip, m (0 inside).
    """

    mission: Mission
    switch_t: float
    waypoints_passed: int
    corridors_passed: int
    start_clipped: bool
    final_clipped: bool
    final_outside_m: float = 0.0


def remaining_steps(horizon_s: float, dt_s: float, min_steps: int = MIN_STEPS) -> int:
    """ZOH intervals for ``horizon_s`` at a step of about ``dt_s`` (never longer).

    A horizon within 1e-6 steps of a whole number of steps gets exactly
    that many (a switch on a node of the plan keeps its grid).
    """
    return max(min_steps, math.ceil(horizon_s / dt_s - 1e-6))


def _clip(m: Mission, position: np.ndarray) -> tuple[np.ndarray, bool]:
    clipped = np.clip(position, m.room_lower, m.room_upper)
    return clipped, bool(np.any(clipped != position))


def remaining_mission(
    base: Mission,
    switch_t: float,
    position_world: np.ndarray,
    velocity_world: np.ndarray,
    steps: int,
    final_position_world: np.ndarray | None = None,
    final_velocity_world: np.ndarray | None = None,
    start_accel_world: np.ndarray | None = None,
) -> Remaining:
    """The rest of ``base`` from the state (position m, velocity m/s) at ``switch_t``.

    Args:
        base: the mission on the mission clock, arriving at ``base.tf``.
        switch_t: when the remaining mission starts, mission clock, s.
        position_world: start position, m, (3,).
        velocity_world: start velocity, m/s, (3,).
        steps: ZOH intervals over the remaining ``base.tf - switch_t`` s.
        final_position_world: replaces the mission's final position (a
            target), m; None keeps it.
        final_velocity_world: replaces the final velocity, m/s.
        start_accel_world: the u flown just before ``switch_t``, m/s^2; with
            a finite ``jerk_max`` the first u stays within one step's change
            of it (`Mission.start_accel`).

    Raises:
        ValueError: nothing remains (``switch_t >= base.tf``) or ``steps < 2``.
    """
    horizon = base.tf - switch_t
    if not horizon > 0:
        raise ValueError(
            f"switch_t = {switch_t} s: expected before the arrival at {base.tf} s"
        )
    if steps < 2:
        raise ValueError(f"steps = {steps}: expected >= 2")
    dt = horizon / steps
    waypoints = tuple(
        dataclasses.replace(w, time=min(horizon, w.time - switch_t))
        for w in base.waypoints
        if waypoint_node(w.time - switch_t, dt) >= 1
    )
    corridors = tuple(
        _shifted(c, switch_t, dt, horizon)
        for c in base.corridors
        if c.end - switch_t >= dt / 2
    )
    start, start_clipped = _clip(base, np.asarray(position_world, float))
    wanted = (
        base.final_position if final_position_world is None else final_position_world
    )
    final, final_clipped = _clip(base, np.asarray(wanted, float))
    final_v = (
        base.final_velocity if final_velocity_world is None else final_velocity_world
    )
    mission = dataclasses.replace(
        base,
        name=base.name if base.name.endswith(":replan") else f"{base.name}:replan",
        tf=horizon,
        steps=int(steps),
        time_mode=TimeMode.FIXED,
        start_position=start,
        start_velocity=np.asarray(velocity_world, float),
        final_position=final,
        final_velocity=np.asarray(final_v, float),
        waypoints=waypoints,
        corridors=corridors,
        start_accel=start_accel_world,
    )
    return Remaining(
        mission=mission,
        switch_t=float(switch_t),
        waypoints_passed=len(base.waypoints) - len(waypoints),
        corridors_passed=len(base.corridors) - len(corridors),
        start_clipped=start_clipped,
        final_clipped=final_clipped,
        final_outside_m=float(np.linalg.norm(final - np.asarray(wanted, float))),
    )


def _shifted(c: Corridor, switch_t: float, dt: float, horizon: float) -> Corridor:
    """``c`` on the remaining clock, from node 1 at the earliest."""
    end = min(horizon, c.end - switch_t)
    start = min(end, max(c.start - switch_t, dt / 2))
    return dataclasses.replace(c, start=start, end=end)


def rescheduled(base: Mission, switch_t: float, horizon_s: float) -> Mission:
    """``base`` with its arrival moved to ``switch_t + horizon_s``.

    Timed constraints after ``switch_t`` scale with the remaining time (as
    `Mission.with_tf` scales them with tf): a waypoint halfway between now
    and the arrival stays halfway. Earlier ones keep their times.
    """
    old = base.tf - switch_t
    scale = horizon_s / old if old > 0 else 1.0

    def moved(t: float) -> float:
        return t if t <= switch_t else switch_t + (t - switch_t) * scale

    tf = switch_t + horizon_s
    return dataclasses.replace(
        base,
        tf=tf,
        waypoints=tuple(
            dataclasses.replace(w, time=min(tf, moved(w.time)))
            for w in base.waypoints
            if isinstance(w, Waypoint)
        ),
        corridors=tuple(
            dataclasses.replace(
                c, start=min(tf, moved(c.start)), end=min(tf, moved(c.end))
            )
            for c in base.corridors
        ),
    )
