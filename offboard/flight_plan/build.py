"""Take-off, hold and landing around a mission plan: the whole `FlightPlan`.

Take-off and landing are lossless-convex plans too, planned like the
mission with the same vehicle: the minimum feasible time is found, then the
segment is planned at ``SLOW_FACTOR`` times that (a gentle, not a
thrust-saturated, manoeuvre), at least ``MIN_SEGMENT_S``. Their room is the
box between the two ends (``BOX_MARGIN`` wider), so a fuel-optimal transfer
cannot overshoot its height and come back (a take-off planned in the whole
room climbed 27-38 cm above its end); a transfer that cannot stay in that
box (a landing begun while moving) is planned in the mission's room. The
landing ends at rest ``FLARE_HEIGHT`` above the ground, then the reference
sinks at ``TOUCHDOWN_SPEED`` to below it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from offboard.flight_plan.segments import FlightPlan, Segment
from offboard.mission.model import Mission, TimeMode
from offboard.planning import InfeasibleMission, Plan, PlannerSettings, plan

SLOW_FACTOR = 2.5
"""Take-off and landing last this many times their minimum time."""
MIN_SEGMENT_S = 2.0
"""Shortest take-off or landing, s."""
THRUST_MARGIN = 0.75
"""Take-off and landing plan with this share of the thrust range (headroom
for the tracker: a fuel-optimal transfer otherwise brakes at full thrust)."""
FLARE_HEIGHT = 0.08
"""The landing plan ends at rest this high above the ground, m ..."""
TOUCHDOWN_SPEED = 0.25
"""... then the reference descends at this speed, m/s, to below the ground."""
TAKEOFF_STEPS = 40
"""ZOH intervals of a take-off or landing plan."""
BOX_MARGIN = 0.005
"""The transfer's box reaches this far beyond its two ends, m ..."""
BRAKE_M_S2 = 2.5
"""... and beyond where a moving vehicle stops braking at this, m/s^2 (a
quarter of gravity)."""
DEFAULT_SETTINGS = PlannerSettings()


def transfer_plan(
    mission: Mission, name: str, p0, v0, p1, v1, settings: PlannerSettings
) -> Plan:
    """A gentle lossless-convex transfer between two states, inside their box.

    Raises:
        InfeasibleMission: not even in the mission's room.
    """
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    lower = mission.room_lower.copy()
    lower[2] = min(lower[2], p0[2], p1[2])  # the ground may lie below the room floor
    upper = mission.room_upper.copy()
    box = _box(p0, np.asarray(v0, float), p1, (lower, upper))
    if np.all(box[0] <= box[1]):  # else an end outside the room: its plan says so
        try:
            return _transfer(mission, name, p0, v0, p1, v1, settings, box)
        except InfeasibleMission:
            pass
    return _transfer(mission, name, p0, v0, p1, v1, settings, (lower, upper))


def _box(
    p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, room: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """The transfer's box: between its ends' heights, and across if it starts at rest.

    From rest the box is the one spanned by the two ends (``BOX_MARGIN``
    wider). Moving, the vehicle must brake first, and how far is the
    plan's to choose: the box keeps only the heights (no climb above the
    higher end, no dip below the lower) and the room's walls (a box sized
    to a braking distance made the plan brake harder than the vehicle
    follows).
    """
    lo, hi = room[0].copy(), room[1].copy()
    axes = slice(0, 3) if not np.any(v0) else slice(2, 3)
    stop = p0 + v0 * np.abs(v0) / (2.0 * BRAKE_M_S2)  # where a gentle braking ends
    lo[axes] = np.maximum(
        np.minimum.reduce([p0, p1, stop])[axes] - BOX_MARGIN, lo[axes]
    )
    hi[axes] = np.minimum(
        np.maximum.reduce([p0, p1, stop])[axes] + BOX_MARGIN, hi[axes]
    )
    return lo, hi


def _transfer(
    mission: Mission, name: str, p0, v0, p1, v1, settings: PlannerSettings,
    room: tuple[np.ndarray, np.ndarray],
) -> Plan:  # fmt: skip
    """The transfer in ``room`` (lower, upper corners, world, m)."""
    v = mission.vehicle
    gentle_thrust = v.thrust_min + THRUST_MARGIN * (v.thrust_max - v.thrust_min)
    base = dataclasses.replace(
        mission,
        vehicle=dataclasses.replace(v, thrust_max=gentle_thrust),
        name=f"{mission.name}:{name}",
        steps=TAKEOFF_STEPS,
        room_lower=room[0],
        room_upper=room[1],
        start_position=np.asarray(p0, float),
        start_velocity=np.asarray(v0, float),
        final_position=np.asarray(p1, float),
        final_velocity=np.asarray(v1, float),
        waypoints=(),
        corridors=(),
        time_mode=TimeMode.MIN_TIME,
        tf=1.0,
    )
    fastest = plan(base, settings).tf
    gentle = dataclasses.replace(
        base, time_mode=TimeMode.FIXED, tf=max(MIN_SEGMENT_S, SLOW_FACTOR * fastest)
    )
    return plan(gentle, settings)


def build_flight(
    mission: Mission,
    mission_plan: Plan,
    ground_position: np.ndarray | None,
    hold_s: float = 1.0,
    settings: PlannerSettings = DEFAULT_SETTINGS,
) -> FlightPlan:
    """Take-off (when ``ground_position`` is given), mission, hold, landing.

    Raises:
        InfeasibleMission: a take-off or landing cannot be planned.
    """
    segments: list[Segment] = []
    t = 0.0
    zero = np.zeros(3)
    if ground_position is not None:
        start = (mission.start_position, mission.start_velocity)
        takeoff = transfer_plan(mission, "takeoff", ground_position, zero, *start,
                                settings)  # fmt: skip
        segments.append(Segment("takeoff", t, takeoff.tf, takeoff))
        t += takeoff.tf
    segments.append(Segment("mission", t, mission_plan.tf, mission_plan))
    t += mission_plan.tf
    final = mission.final_position
    if hold_s > 0 and not np.any(mission.final_velocity):  # hold only at rest
        segments.append(Segment("hold", t, hold_s, None, hold_position=final.copy()))
        t += hold_s
    ground_z = 0.0 if ground_position is None else float(ground_position[2])
    segments += _landing(mission, final, mission.final_velocity, ground_z, t, settings)
    return FlightPlan(tuple(segments), mission.gravity.copy())


def _landing(
    mission: Mission, p, v, ground_z: float, t: float, settings: PlannerSettings
) -> list[Segment]:
    """A planned descent to just above the ground, then a slow touchdown."""
    flare = np.array([p[0], p[1], ground_z + FLARE_HEIGHT])
    landing = transfer_plan(mission, "landing", p, v, flare, np.zeros(3), settings)
    sink = np.array([0.0, 0.0, -TOUCHDOWN_SPEED])
    touchdown_s = 2 * FLARE_HEIGHT / TOUCHDOWN_SPEED  # ends FLARE_HEIGHT underground
    return [
        Segment("land", t, landing.tf, landing),
        Segment("touchdown", t + landing.tf, touchdown_s, None, flare, sink),
    ]


def landing_from(
    mission: Mission,
    position: np.ndarray,
    velocity: np.ndarray,
    ground_z: float,
    start_t: float,
    settings: PlannerSettings = DEFAULT_SETTINGS,
) -> FlightPlan:
    """A landing from the current state (Ctrl-C in flight), starting at ``start_t``."""
    segments = _landing(mission, position, velocity, ground_z, start_t, settings)
    return FlightPlan(tuple(segments), mission.gravity.copy())
