"""A whole flight as a sequence of planned segments on one time line.

take-off (ground -> the mission's start state), the mission itself, a hold
at its final state, and a landing (final state -> the ground below it).
Take-off and landing are lossless-convex plans too, planned like the
mission with the same vehicle and room: the minimum feasible time is found,
then the segment is planned at ``SLOW_FACTOR`` times that (a gentle, not a
thrust-saturated, manoeuvre), at least ``MIN_SEGMENT_S``.

`FlightPlan.reference(t)` gives the reference position, velocity and
feed-forward u (world frame, z up) at flight time t (s since the take-off
began); after the last segment it holds the landing point with u = -g.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from offboard.mission import Mission, TimeMode
from offboard.planning import Plan, PlannerSettings, plan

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
DEFAULT_SETTINGS = PlannerSettings()


@dataclass(frozen=True)
class Segment:
    """One part of the flight: a plan (or a hold) from ``start_t`` for ``duration``."""

    name: str
    start_t: float
    duration: float
    plan: Plan | None
    hold_position: np.ndarray | None = None
    hold_velocity: np.ndarray | None = None

    @property
    def end_t(self) -> float:
        """When the segment ends, s of flight time."""
        return self.start_t + self.duration


@dataclass(frozen=True)
class Reference:
    """Where the vehicle should be at one instant (world, SI)."""

    position: np.ndarray
    velocity: np.ndarray
    u: np.ndarray
    segment: str


@dataclass(frozen=True)
class FlightPlan:
    """The segments in order, back to back."""

    segments: tuple[Segment, ...]
    gravity: np.ndarray

    @property
    def duration(self) -> float:
        """Flight time from take-off start to touchdown, s."""
        return self.segments[-1].end_t

    def segment(self, name: str) -> Segment | None:
        """The segment called ``name``, if the flight has one."""
        return next((s for s in self.segments if s.name == name), None)

    def segment_at(self, t: float) -> Segment:
        """The segment flying at flight time ``t`` (the last one after the end)."""
        for s in self.segments:
            if t < s.end_t:
                return s
        return self.segments[-1]

    def reference(
        self, t: float, ff_lead_s: float = 0.0, ff_lead_z_s: float = 0.0
    ) -> Reference:
        """Reference state at flight time ``t``, feed-forward ``ff_lead_s`` later.

        The lead lets the horizontal feed-forward anticipate the onboard
        attitude loop's lag (the vehicle tilts ~0.1-0.2 s after it is asked
        to). The vertical part acts through the collective thrust, which the
        motors follow faster, so it has its own lead ``ff_lead_z_s``. The
        position and velocity references are not shifted.
        """
        ref = self._reference(t)
        u = ref.u.copy()
        for axes, lead in ((slice(0, 2), ff_lead_s), (slice(2, 3), ff_lead_z_s)):
            if lead > 0:  # across segment ends too: the states join there
                u[axes] = self._reference(t + lead).u[axes]
        return Reference(ref.position, ref.velocity, u, ref.segment)

    def _reference(self, t: float) -> Reference:
        s = self.segment_at(t)
        if s.plan is None:  # a hold, or a constant-velocity descent
            vel = np.zeros(3) if s.hold_velocity is None else s.hold_velocity
            tau = min(max(t - s.start_t, 0.0), s.duration)
            return Reference(s.hold_position + vel * tau, vel, -self.gravity, s.name)
        tau = t - s.start_t
        pos, vel, u = s.plan.sample(tau)
        return Reference(pos, vel, u, s.name)


def with_margins(
    mission: Mission,
    thrust_margin: float,
    tilt_margin: float,
    jerk_max: float = math.inf,
) -> Mission:
    """``mission`` with its thrust range narrowed, tilt cone shrunk, jerk limited.

    A fuel-optimal plan rides its thrust bounds (bang-bang) and its cone,
    leaving the tracking feedback nothing to act with. The runner plans with
    ``thrust_margin`` (a share of the range, at each end) and ``tilt_margin``
    (rad) kept back; the tracker still limits its command to the true
    envelope. ``jerk_max`` (m/s^3; the mission's own limit if that is
    lower) keeps the thrust vector turning no faster than the onboard
    attitude loop follows. The plan stays lossless-convex and feasible for
    the vehicle.
    """
    v = with_jerk_limit(mission, jerk_max).vehicle
    span = v.thrust_max - v.thrust_min
    tight = dataclasses.replace(
        v,
        thrust_min=v.thrust_min + thrust_margin * span,
        thrust_max=v.thrust_max - thrust_margin * span,
        tilt_max=v.tilt_max - tilt_margin,
    )
    return dataclasses.replace(mission, vehicle=tight)


def with_jerk_limit(mission: Mission, jerk_max: float) -> Mission:
    """``mission`` with ``|du/dt| <= jerk_max`` (m/s^3) unless its own is lower.

    Take-off and landing segments planned from it (`build_flight`) inherit
    the limit, so every segment joins the next without a thrust step.
    """
    v = mission.vehicle
    limited = dataclasses.replace(v, jerk_max=min(v.jerk_max, jerk_max))
    return dataclasses.replace(mission, vehicle=limited)


def transfer_plan(
    mission: Mission, name: str, p0, v0, p1, v1, settings: PlannerSettings
) -> Plan:
    """A gentle lossless-convex transfer between two states in the mission's room."""
    lower = mission.room_lower.copy()
    lower[2] = min(lower[2], p0[2], p1[2])  # the ground may lie below the room floor
    v = mission.vehicle
    gentle_thrust = v.thrust_min + THRUST_MARGIN * (v.thrust_max - v.thrust_min)
    base = dataclasses.replace(
        mission,
        vehicle=dataclasses.replace(v, thrust_max=gentle_thrust),
        name=f"{mission.name}:{name}",
        steps=TAKEOFF_STEPS,
        room_lower=lower,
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
