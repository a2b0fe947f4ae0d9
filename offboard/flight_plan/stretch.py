"""A mission feasible as written but not with the flight's margins: its tf under them.

The runner plans a mission with thrust and tilt kept back and the thrust
rate limited (`with_margins`). A mission that ``offboard plan`` solves can
then have no plan at its fixed tf (a fuel-optimal plan near its limits
has no room for them). `plan_with_margins` tells that case apart from a
mission infeasible as written, finds the minimum tf under the margins
(the planner's minimum-time search, `TimeMode.MIN_TIME`, on the margined
mission) and, when asked to stretch, plans the mission at that tf plus
`STRETCH_SLACK` (rounded up to `STRETCH_ROUND_S`), its waypoint and
corridor times scaled in proportion (`Mission.with_tf`: a waypoint at half
of tf stays at half of the flight).

A mission whose tf is searched (``tf = "min"`` or ``"min_fuel"``) has its
tf found under the margins in the first place (a longer one than as
written); it is margins-infeasible only when no tf up to the search's limit
(100 times the reference tf) is feasible with them, and is never stretched.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from offboard.flight_plan.margins import describe_margins, with_margins
from offboard.mission.model import Mission, TimeMode
from offboard.planning import InfeasibleMission, Plan, PlannerSettings, plan

STRETCH_SLACK = 0.01
"""A stretched mission flies at this share above the minimum tf (off the edge)."""
STRETCH_ROUND_S = 0.01
"""... rounded up to a multiple of this, s."""
DEFAULT_SETTINGS = PlannerSettings()


@dataclass(frozen=True)
class Margins:
    """The flight's margins (`with_margins`).

    Attributes:
        thrust: share of the thrust range kept back at each end.
        tilt_rad: the tilt cone narrowed by this, rad.
        jerk_max: the thrust vector's rate limit, m/s^3.
    """

    thrust: float
    tilt_rad: float
    jerk_max: float

    def apply(self, mission: Mission) -> Mission:
        """``mission`` as flown: with these margins."""
        return with_margins(mission, self.thrust, self.tilt_rad, self.jerk_max)

    def describe(self) -> str:
        """The margins in words."""
        return describe_margins(self.thrust, self.tilt_rad, self.jerk_max)


class MarginsInfeasible(Exception):
    """Feasible as written, infeasible with the flight's margins.

    Attributes:
        tf_min: the minimum tf under the margins, s, or None (no tf found,
            or the mission's tf is searched).
    """

    def __init__(self, message: str, tf_min: float | None):
        super().__init__(message)
        self.tf_min = tf_min


@dataclass(frozen=True)
class FlownPlan:
    """The plan a flight flies and the missions behind it.

    Attributes:
        written: the mission as written, at the tf flown (stretched or not).
        flown: ``written`` with the flight's margins: what was planned.
        plan: the plan of ``flown``.
        stretched_from: the tf as written when it was stretched, s, else None.
    """

    written: Mission
    flown: Mission
    plan: Plan
    stretched_from: float | None = None


def plan_with_margins(
    mission: Mission,
    margins: Margins,
    stretch: bool = False,
    settings: PlannerSettings = DEFAULT_SETTINGS,
) -> FlownPlan:
    """Plan ``mission`` with ``margins``; with ``stretch`` at a longer tf if needed.

    Raises:
        InfeasibleMission: infeasible as written (the diagnosis ``offboard
            plan`` gives for it).
        MarginsInfeasible: feasible as written, not with the margins (and
            not stretched: not asked, the tf is searched, or none found).
        SolverFailed: solver trouble in any of the solves (the plan, the
            diagnosis, the minimum-tf search).
        MissionError: the tilt limit is within the tilt margin.
    """
    flown = margins.apply(mission)
    try:
        return FlownPlan(mission, flown, plan(flown, settings, diagnose=False))
    except InfeasibleMission:
        pass
    plan(mission, settings)  # infeasible as written: offboard plan's diagnosis
    if mission.time_mode is not TimeMode.FIXED:
        raise MarginsInfeasible(margins_message(mission, margins, None), None)
    tf_min = margined_tf_min(flown, settings)
    if stretch and tf_min is not None:
        for tf in (stretched_tf(tf_min), tf_min):  # tf_min: the search's feasible end
            try:
                at = plan(flown.with_tf(tf), settings, diagnose=False)
            except InfeasibleMission:  # feasibility not monotone in tf: rare
                continue
            return FlownPlan(mission.with_tf(tf), flown.with_tf(tf), at, mission.tf)
    raise MarginsInfeasible(margins_message(mission, margins, tf_min), tf_min)


def margined_tf_min(flown: Mission, settings: PlannerSettings) -> float | None:
    """The minimum feasible tf of ``flown``, s (to the search's tolerance), or None.

    Timed constraints scale with tf. Without obstacles: the planner's
    minimum-time search (a proof: no tf below it is feasible). A mission
    with obstacles is planned by sequential convex programming, at a
    fixed tf only and by a local method whose failures prove nothing
    (feasible at some tf, not at a longer one): it is searched upwards from
    its tf as written, one plan per probe (`_upward_tf_min`).

    Raises:
        SolverFailed: solver trouble in a probe.
    """
    if flown.obstacles:
        return _upward_tf_min(flown, settings)
    searched = dataclasses.replace(flown, time_mode=TimeMode.MIN_TIME)
    try:
        return plan(searched, settings, diagnose=False).tf
    except InfeasibleMission:
        return None


UPWARD_GROWTH = 1.1
"""Each probe of the upward search tries this times the last tf."""


def _upward_tf_min(flown: Mission, settings: PlannerSettings) -> float | None:
    """The shortest tf above ``flown.tf`` that plans (to the tolerance), or None.

    Grows tf by `UPWARD_GROWTH` until a plan is found (None past 100 times
    tf), then bisects between the last failure and it.
    """

    def feasible(tf: float) -> bool:
        try:
            plan(flown.with_tf(tf), settings, diagnose=False)
        except InfeasibleMission:
            return False
        return True

    lo, hi = flown.tf, flown.tf * UPWARD_GROWTH
    while not feasible(hi):
        lo, hi = hi, hi * UPWARD_GROWTH
        if hi > 100 * flown.tf:
            return None
    while hi - lo > settings.tf_tolerance * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def stretched_tf(tf_min: float) -> float:
    """The tf a stretched mission flies, s: `STRETCH_SLACK` above ``tf_min``, up."""
    steps = math.ceil(tf_min * (1 + STRETCH_SLACK) / STRETCH_ROUND_S - 1e-9)
    return round(steps * STRETCH_ROUND_S, 9)


def margins_message(mission: Mission, margins: Margins, tf_min: float | None) -> str:
    """Why a mission feasible as written is not flown, and what to do."""
    head = (
        f"mission '{mission.name}' is feasible as written but infeasible with "
        f"the flight's margins ({margins.describe()})"
    )
    if mission.time_mode is not TimeMode.FIXED:
        return (
            f"{head} at any final time the {mission.time_mode.value!r} search "
            "tries (up to 100 times the reference tf); widen the vehicle's "
            "limits or ease the waypoints."
        )
    if tf_min is None:
        return (
            f"{head} at tf = {mission.tf:g} s, and at any final time up to 100 "
            "times that; widen the vehicle's limits or ease the waypoints."
        )
    local = (
        " (above tf as written: keep-outs are planned by sequential convex "
        "programming, a local method)"
        if mission.obstacles
        else ""
    )
    return (
        f"{head} at tf = {mission.tf:g} s; the minimum tf under the margins is "
        f"{tf_min:.3f} s{local}: --stretch flies it at "
        f"{stretched_tf(tf_min):.2f} s (waypoint and corridor times scaled with tf)."
    )
