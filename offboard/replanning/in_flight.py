"""Replanning inside the runner's setpoint loop: when, from what, and the new flight.

Inline, not in a worker thread, by measurement: a worker running plan()
in a loop while the main thread ticks every 1 ms stretches the main
thread's worst gap to 23 ms (p99 5 ms; the GIL is held through most of
plan(): formulation, checks, the solver call), while inline the setpoint
loop loses exactly one solve time: with Clarabel a median of 4-7 ms wall,
p99 5-13 ms, on the thesis missions at N = 30-50 (`tools/bench_replan.py`).
The replan runs *after* a tick's setpoint is sent, so it delays the next
tick, never the one being sent; at 1x a 10 ms tick absorbs it, at 3x
(3.3 ms wall ticks) one or two ticks are skipped per replan, far inside
the vehicle's 0.4 s offboard-loss limit.

Each replan (every ``1 / rate_hz`` vehicle s in the mission segment):

1. the switch time is the current plan's first node at least the expected
   latency ahead (recent worst latency plus one tick);
2. the estimate is predicted to the switch time;
3. with a target, its position (predicted to the arrival) plus the offset
   and its velocity become the final state, arriving ``follow_horizon_s``
   after the switch (a whole number of steps) while the mission time lasts;
   then one last replan stops at the target at rest;
4. an accepted plan replaces the mission from the switch time on (the old
   plan flies until then) and the hold and landing move with its end;
   a landing whose start moved is planned again when the hold begins.

Between replans (a tick with no replan due), and for the first replan
during the take-off, the replanner prepares the next one
(`Replanner.prepare`): it plans the tail of the current plan from the
switch times expected next, once per remaining-mission shape, so the
replan itself finds that shape's structure, solver and screened rows kept
and is a data update (without a target: a target's final state is not
known ahead). It prepares the node due and, when the replan's tick may
come late enough to cross to the next node, that one too: on Table 4.3 (a
node every 80 ms, a replan every 50) one replan in five crossed and built
its structure in flight, which was the p99 (15 ms against 7).

After ``max_failures`` rejections in a row the mission is abandoned: hold
where the estimate is for the hold time, land, and end with
``Outcome.REPLAN_FAILED``.
"""

from __future__ import annotations

import dataclasses
import gc
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np

from offboard.flight_plan import FLARE_HEIGHT, FlightPlan, Segment, landing_from
from offboard.guidance.estimation import Estimate
from offboard.guidance.tracking_error import ErrorStats
from offboard.mission.model import Mission
from offboard.planning import Plan
from offboard.replanning.replanner import Replanner, ReplanResult, ReplanSettings
from offboard.replanning.target import TargetSource

AFTER_MISSION = ("hold", "land", "touchdown")
TARGET_SETTLE_S = 3.0
"""Target-following error counts from this long after the first target, s."""
KEEP_S = 2.0
"""Finished mission segments older than this are dropped from the flight, s."""


@contextmanager
def collector_paused() -> Iterator[None]:
    """No automatic garbage collection inside the block (a replan's latency).

    A replan allocates thousands of objects, enough to trigger the
    collector: of 120 flown replans two paused 1-2 ms in it, one of them
    among the slowest four. The collection comes due at the next allocation
    after the block, in the tick loop, whose 10 ms ticks absorb it.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


class FlightReplanning:
    """Replans the mission segment of one flight.

    Args:
        mission: the mission landings are planned in (room, vehicle, jerk limit).
        flown: the mission as flown (margins applied).
        first_plan: the mission plan the flight starts with.
        flight: the flight plan (take-off, mission, hold, landing).
        settings: replan settings.
        clock: vehicle time now, s.
        target: a FOLLOW_TARGET source, or None to keep the mission's final.
        target_offset_world: added to the target position, m.
        hold_s: hold time after a replanning failure, s.
    """

    def __init__(
        self,
        mission: Mission,
        flown: Mission,
        first_plan: Plan,
        flight: FlightPlan,
        settings: ReplanSettings,
        clock: Callable[[], float],
        target: TargetSource | None = None,
        target_offset_world: np.ndarray | None = None,
        hold_s: float = 3.0,
    ):
        self.mission = mission
        self.settings = settings
        self.replanner = Replanner(flown, first_plan, settings, clock)
        seg = flight.segment("mission")
        assert seg is not None
        self.mission_start_ft = seg.start_t
        self.mission_end_t = flown.tf
        self.target = target
        self.offset = (
            np.zeros(3)
            if target_offset_world is None
            else np.asarray(target_offset_world, float)
        )
        self.hold_s = hold_s
        self.done = False
        self.failed = False
        self.landing_stale = False
        self._next_mt = 0.0
        self._period = settings.period_s
        self.results: list[ReplanResult] = []
        self.flight_t0 = 0.0
        """Vehicle time of flight time 0, s (the runner sets it at take-off)."""
        self.target_error = ErrorStats()
        """|estimate - (target + offset)| in the mission segment after settling, m."""
        self._first_target_t: float | None = None

    def _lead_s(self, tick_s: float) -> float:
        recent = self.replanner.latencies_s[-20:]
        return (max(recent) if recent else self._period) + tick_s

    def _prepare(self, tick_s: float) -> None:
        """Prepare the switch nodes the next replan may take, one plan per tick.

        The next replan runs on the first tick at or after its due time, so
        it looks for its switch node from up to one tick later than due: when
        that crosses a node of the plan (a node every ``dt``, ticks every
        ``tick_s``: about ``tick_s / dt`` of the replans), both nodes' shapes
        are prepared.
        """
        lead = self._lead_s(tick_s)
        earliest = self._next_mt + lead
        for t in (earliest, earliest + tick_s):
            if self.replanner.prepare(self.replanner.switch_time(t)):
                return

    def step(
        self,
        ft: float,
        t: float,
        estimate: Callable[[float], Estimate],
        flight: FlightPlan,
        tick_s: float,
    ) -> FlightPlan | None:
        """One look at flight time ``ft`` (vehicle time ``t``); a new flight or None.

        Args:
            ft: flight time now, s.
            t: vehicle time now, s.
            estimate: the observer's estimate at a vehicle time.
            flight: the flight being flown.
            tick_s: setpoint period, s.
        """
        segment = flight.segment_at(ft).name
        if segment == "hold" and self.landing_stale:
            return self._replan_landing(flight)
        if segment == "mission" and not self.failed:
            self._account_target(t, estimate)
        if self.done or self.failed or segment != "mission":
            if self.target is None and not self.results and ft < self.mission_start_ft:
                self._prepare(tick_s)  # the first replan, during the take-off
            return None
        mt = ft - self.mission_start_ft
        if mt < self._next_mt:
            if self.target is None:  # idle: warm the planner for the next replan
                self._prepare(tick_s)
            return None
        self._next_mt = mt + self._period
        switch = self.replanner.switch_time(mt + self._lead_s(tick_s))
        final_p = final_v = arrival = None
        if self.target is not None and self.target.latest is not None:
            final_p, final_v, arrival = self._target_final(switch)
        elif not self.replanner.active(switch):
            self.done = True
            return None
        est = estimate(t + (switch - mt))
        with collector_paused():
            result = self.replanner.replan(
                switch,
                est.position_world,
                est.velocity_world,
                final_p,
                final_v,
                arrival,
            )
        self.results.append(result)
        if result.accepted:
            return self._spliced(flight, result.plan, switch, final_p is not None)
        if self.replanner.failed:
            self.failed = True
            now = estimate(t)
            return self._hold_and_land(flight, ft, now.position_world)
        return None

    def _account_target(self, t: float, estimate: Callable[[float], Estimate]) -> None:
        """The distance to the target now, once it has had time to settle."""
        if self.target is None or self.target.latest is None:
            return
        if self._first_target_t is None:
            self._first_target_t = t
        if t - self._first_target_t >= TARGET_SETTLE_S:
            p, _ = self.target.latest.predicted(t)
            error = np.linalg.norm(estimate(t).position_world - (p + self.offset))
            self.target_error.add(float(error))

    def _target_final(self, switch: float):
        """Final position, velocity and arrival (mission clock) from the target."""
        dt = self.replanner.plan.dt
        steps = max(2, round(self.settings.follow_horizon_s / dt))
        arrival = switch + steps * dt
        ft_arrival = self.mission_start_ft + arrival
        assert self.target is not None and self.target.latest is not None
        # the target's time is vehicle time; the mission clock runs with it
        t_arrival = self._vehicle_t(ft_arrival)
        now = self._vehicle_t(self.mission_start_ft + switch)
        p, v = self.target.latest.predicted(t_arrival, now)
        if switch >= self.mission_end_t:  # the follow is over: stop at it
            self.done = True
            v = np.zeros(3)
        return p + self.offset, v, arrival

    def _vehicle_t(self, ft: float) -> float:
        return self.flight_t0 + ft

    def _spliced(
        self, flight: FlightPlan, plan: Plan, switch: float, moved_final: bool
    ) -> FlightPlan:
        switch_ft = self.mission_start_ft + switch
        kept: list[Segment] = []
        for s in flight.segments:
            if s.name in AFTER_MISSION:
                continue
            if s.name != "mission":
                kept.append(s)
            elif s.start_t < switch_ft and s.end_t > switch_ft - KEEP_S:
                end = min(s.end_t, switch_ft)  # never longer: it flew until then
                kept.append(dataclasses.replace(s, duration=end - s.start_t))
        new = Segment("mission", switch_ft, plan.tf, plan)
        after = [s for s in flight.segments if s.name in AFTER_MISSION]
        shift = new.end_t - after[0].start_t if after else 0.0
        final = plan.position[-1].copy()
        moved: list[Segment] = []
        for s in after:
            s = dataclasses.replace(s, start_t=s.start_t + shift)
            if s.name == "hold":
                if np.linalg.norm(s.hold_position - final) > 1e-3:
                    self.landing_stale = True
                s = dataclasses.replace(s, hold_position=final)
            moved.append(s)
        if moved_final and not any(s.name == "hold" for s in moved):
            self.landing_stale = True
        return FlightPlan(tuple(kept + [new] + moved), flight.gravity)

    def _ground_z(self, flight: FlightPlan) -> float:
        touchdown = flight.segment("touchdown")
        if touchdown is None or touchdown.hold_position is None:
            return 0.0
        return float(touchdown.hold_position[2]) - FLARE_HEIGHT

    def _replan_landing(self, flight: FlightPlan) -> FlightPlan:
        """The landing again, from the hold's (moved) position."""
        self.landing_stale = False
        hold = flight.segment("hold")
        assert hold is not None and hold.hold_position is not None
        landing = landing_from(self.mission, hold.hold_position, np.zeros(3),
                               self._ground_z(flight), hold.end_t)  # fmt: skip
        kept = [s for s in flight.segments if s.name not in ("land", "touchdown")]
        return FlightPlan(tuple(kept) + landing.segments, flight.gravity)

    def _hold_and_land(
        self, flight: FlightPlan, ft: float, position: np.ndarray
    ) -> FlightPlan:
        """Abandon the mission: hold at ``position`` from ``ft``, then land."""
        kept = [
            dataclasses.replace(s, duration=max(0.0, ft - s.start_t))
            if s.end_t > ft
            else s
            for s in flight.segments
            if s.start_t < ft and s.name not in AFTER_MISSION
        ]
        hold = Segment("hold", ft, self.hold_s, None, hold_position=position.copy())
        landing = landing_from(self.mission, position, np.zeros(3),
                               self._ground_z(flight), hold.end_t)  # fmt: skip
        return FlightPlan(tuple(kept) + (hold,) + landing.segments, flight.gravity)

    def summary(self) -> dict[str, object]:
        """The replanner's counts and latencies, and how the replanning ended."""
        out = self.replanner.summary()
        out["failed"] = self.failed
        if self.target is not None:
            out["target_messages"] = self.target.received
            out["target_ignored"] = self.target.ignored
            out["target_rms_m"] = self.target_error.rms
            out["target_max_m"] = self.target_error.max
            out["target_samples"] = self.target_error.n
        return out
