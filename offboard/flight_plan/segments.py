"""A whole flight as planned segments on one time line, and its reference.

A `FlightPlan` is take-off (ground -> the mission's start state), the
mission itself, a hold at its final state and a landing (final state ->
the ground below it), back to back (`offboard.flight_plan.build`).
`FlightPlan.reference(t)` gives the reference position, velocity and
feed-forward u (world frame, z up, SI) at flight time t (s since the
take-off began); after the last segment it holds the landing point with
u = -g.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from offboard.planning import Plan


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
class FeedForward:
    """How the feed-forward is led for the vehicle flown (`FlightPlan.reference`).

    Attributes:
        lead_s: its attitude lag: the direction's first-order inverse, s.
        lead_z_s: its motors' lag: the size's time lead, s.
        delay_s: how far ahead the direction is taken (the loop's delay and
            what the attitude loop adds beyond its lag), s.
    """

    lead_s: float = 0.0
    lead_z_s: float = 0.0
    delay_s: float = 0.0


NO_FEED_FORWARD = FeedForward()
"""The plan's own ``u``, not led."""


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

    def shifted(self, dt_s: float) -> FlightPlan:
        """This flight with every segment ``dt_s`` later (negative: earlier), s."""
        segments = tuple(
            dataclasses.replace(s, start_t=s.start_t + dt_s) for s in self.segments
        )
        return FlightPlan(segments, self.gravity)

    def reference(self, t: float, ff: FeedForward = NO_FEED_FORWARD) -> Reference:
        """Reference state at flight time ``t``, its feed-forward led by ``ff``.

        The vehicle points its thrust with its attitude loop, close to a
        first-order lag of ``ff.lead_s`` behind a delay ``ff.delay_s``, and
        sets the thrust's size with its motors, ``ff.lead_z_s`` late. So the
        feed-forward's direction is the first-order inverse of the plan's
        direction ``d = u / |u|`` ``ff.delay_s`` ahead, ``d + ff.lead_s
        dd/dt`` (`_turn_rate`), and its size the plan's ``ff.lead_z_s``
        ahead: what the vehicle then delivers is the plan's ``u`` on time, in
        phase and in size (a pure time lead of the direction put the phase
        right but left the braking arcs short by the lag's gain, 0.6-0.8 at
        3-5 rad/s; table_4_2 cf1-2014 1.8 -> 1.1 cm RMS). Across segment ends
        too: the states join there. The position and velocity are not
        shifted.
        """
        ref = self._reference(t)
        u = ref.u.copy()
        if ff.lead_s > 0 or ff.lead_z_s > 0:
            t_dir = t + ff.delay_s
            ahead = self._direction(t_dir) + ff.lead_s * self._turn_rate(t_dir)
            size = float(np.linalg.norm(self._reference(t + ff.lead_z_s).u))
            norm = float(np.linalg.norm(ahead))
            if norm > 0.0:
                u = ahead * (size / norm)
        return Reference(ref.position, ref.velocity, u, ref.segment)

    def _direction(self, t: float) -> np.ndarray:
        """The plan's thrust direction at ``t``, a unit vector (up if none)."""
        u = self._reference(t).u
        norm = float(np.linalg.norm(u))
        return u / norm if norm > 0.0 else np.array([0.0, 0.0, 1.0])

    def _turn_rate(self, t: float) -> np.ndarray:
        """``d/dt`` of the plan's thrust direction at ``t``, 1/s: over half a node.

        The plan's ``u`` is held over each node interval ``dt``; the central
        difference over ``+-dt / 2`` is the slope of the direction drawn
        straight between the intervals' middles. The direction, not ``u``:
        the attitude loop lags the tilt, and a fuel-optimal plan's thrust
        size jumps between its bounds. A hold (no plan) does not turn.
        """
        s = self.segment_at(t)
        if s.plan is None:
            return np.zeros(3)
        h = 0.5 * s.plan.dt
        return (self._direction(t + h) - self._direction(t - h)) / (2.0 * h)

    def _reference(self, t: float) -> Reference:
        s = self.segment_at(t)
        if s.plan is None:  # a hold, or a constant-velocity descent
            vel = np.zeros(3) if s.hold_velocity is None else s.hold_velocity
            tau = min(max(t - s.start_t, 0.0), s.duration)
            return Reference(s.hold_position + vel * tau, vel, -self.gravity, s.name)
        tau = t - s.start_t
        pos, vel, u = s.plan.sample(tau)
        return Reference(pos, vel, u, s.name)
