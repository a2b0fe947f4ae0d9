"""The flight's margins on a mission: thrust and tilt kept back, thrust rate limited.

A fuel-optimal plan rides its bounds; the runner plans with some of the
envelope kept back for the tracking feedback (`with_margins`) and with a
limit on how fast the thrust vector turns (`with_jerk_limit`).
"""

from __future__ import annotations

import dataclasses
import math

from offboard.mission.model import Mission, MissionError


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

    Raises:
        MissionError: the tilt limit is not above ``tilt_margin``.
    """
    v = with_jerk_limit(mission, jerk_max).vehicle
    if v.tilt_max <= tilt_margin:
        raise MissionError(
            "[vehicle].tilt_max_deg",
            round(math.degrees(v.tilt_max), 9),
            f"more than the flight's tilt margin, {math.degrees(tilt_margin):g} deg "
            "(a flight plans with it kept back for the tracking)",
        )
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


def describe_margins(thrust_margin: float, tilt_margin: float, jerk_max: float) -> str:
    """The flight's margins in words, for a message (share, rad, m/s^3)."""
    jerk = "none" if math.isinf(jerk_max) else f"{jerk_max:g} m/s^3"
    return (
        f"thrust margin {100 * thrust_margin:g} % of the range at each end, "
        f"tilt margin {math.degrees(tilt_margin):g} deg, jerk limit {jerk}"
    )
