"""A wait at the mission's start: a swarm's vehicles hover there until all arrive.

`hold_at_start` inserts the wait (a hold at the mission's start,
``WAIT_MAX_S`` long) before the mission; `release_wait` ends it at a given
flight time and moves the later segments up (`offboard.swarm.start_gate`
decides when).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from offboard.flight_plan.segments import FlightPlan, Segment

WAIT_MAX_S = 120.0
"""Longest wait at the start, vehicle s (the swarm runner gives up sooner)."""


def hold_at_start(flight: FlightPlan, mission_start_world: np.ndarray) -> FlightPlan:
    """``flight`` with a ``wait`` (`WAIT_MAX_S`) at the start, before the mission."""
    out: list[Segment] = []
    shift = 0.0
    for s in flight.segments:
        if s.name == "mission":
            start = np.asarray(mission_start_world, float).copy()
            out.append(
                Segment("wait", s.start_t, WAIT_MAX_S, None, hold_position=start)
            )
            shift = WAIT_MAX_S
        out.append(dataclasses.replace(s, start_t=s.start_t + shift))
    return FlightPlan(tuple(out), flight.gravity)


def release_wait(flight: FlightPlan, end_ft: float) -> FlightPlan:
    """``flight`` with its ``wait`` ending at flight time ``end_ft`` (s)."""
    wait = flight.segment("wait")
    assert wait is not None
    end_ft = min(max(end_ft, wait.start_t), wait.end_t)
    shift = end_ft - wait.end_t
    out = []
    for s in flight.segments:
        if s.name == "wait":
            out.append(dataclasses.replace(s, duration=end_ft - s.start_t))
        elif s.start_t >= wait.end_t:
            out.append(dataclasses.replace(s, start_t=s.start_t + shift))
        else:
            out.append(s)
    return FlightPlan(tuple(out), flight.gravity)
