"""A flight plan as recorded: its nodes' samples, segment table and 3D path.

World frame, SI units. A planned node's stamp is
``time_ns((t0 + segment.start_t) + plan.t[k])``; a hold is two samples
(its start and end) with u = -g. Where two segments share a boundary stamp
it is kept once (see `join_blocks`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from offboard.flight_plan import FlightPlan, Segment
from offboard.recording.paths import FloatArray, time_ns

PATH_SAMPLES = 10
"""Points of the drawn planned path per ZOH interval."""


@dataclass(frozen=True)
class SampleBlock:
    """Samples of one segment: stamps, values and who keeps a shared stamp.

    Attributes:
        ns: stamps (n,), integer vehicle ns (`time_ns`).
        values: (n, k) rows, SI units (state [p, v] or input [u, sigma]).
        priority: at a boundary stamp shared with the next or previous
            block, the higher priority keeps it (mission 2, other plans 1,
            holds 0).
    """

    ns: np.ndarray
    values: np.ndarray
    priority: int


def _priority(segment: Segment) -> int:
    """Who keeps a shared boundary stamp: mission > other plans > holds."""
    if segment.plan is None:
        return 0
    return 2 if segment.name == "mission" else 1


def segment_samples(
    segment: Segment, t0: float, gravity: np.ndarray
) -> tuple[SampleBlock, SampleBlock]:
    """The state and input samples of one segment.

    Args:
        segment: a segment of the flight plan (world frame, SI).
        t0: vehicle time of the flight's start, s.
        gravity: the plan's gravity (3,), world, m/s^2 (a hold's u is -g).

    Returns:
        (state block [p, v] at the nodes, m and m/s; input block
        [u, sigma] at each ZOH interval's start, m/s^2).
    """
    start = t0 + segment.start_t
    prio = _priority(segment)
    if segment.plan is not None:
        p = segment.plan
        ns = time_ns(start + p.t)
        state = np.hstack([p.position, p.velocity])
        inputs = np.hstack([p.accel, p.sigma[:, None]])
        return SampleBlock(ns, state, prio), SampleBlock(ns[:-1], inputs, prio)
    vel = np.zeros(3) if segment.hold_velocity is None else segment.hold_velocity
    pos = np.array(
        [segment.hold_position, segment.hold_position + vel * segment.duration]
    )
    ns = time_ns(start + np.array([0.0, segment.duration]))
    state = np.hstack([pos, np.tile(vel, (2, 1))])
    u = -np.asarray(gravity, dtype=float)
    inputs = np.hstack([u, [np.linalg.norm(u)]])[None, :]
    return SampleBlock(ns, state, prio), SampleBlock(ns[:1], inputs, prio)


def join_blocks(blocks: Sequence[SampleBlock]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate blocks; a stamp shared at a boundary is kept once.

    The block of higher priority keeps it (the mission's nodes survive
    exactly); at equal priority the later block does.

    Args:
        blocks: the segments' blocks, in flight order.

    Returns:
        (stamps (n,), integer ns; values (n, k)).
    """
    kept: list[SampleBlock] = []
    for b in blocks:
        if kept and len(kept[-1].ns) and len(b.ns) and kept[-1].ns[-1] == b.ns[0]:
            if kept[-1].priority > b.priority:
                b = SampleBlock(b.ns[1:], b.values[1:], b.priority)
            else:
                a = kept[-1]
                kept[-1] = SampleBlock(a.ns[:-1], a.values[:-1], a.priority)
        kept.append(b)
    ns = np.concatenate([b.ns for b in kept])
    values = np.concatenate([b.values for b in kept])
    return ns, values


def segment_table(flight: FlightPlan, t0: float) -> list[dict[str, object]]:
    """Name, start and end of every segment, as stored in the recording.

    Args:
        flight: the flight plan.
        t0: vehicle time of the flight's start, s.

    Returns:
        One ``{"name", "start_s", "end_s"}`` per segment, vehicle s.
    """
    return [
        {"name": s.name, "start_s": t0 + s.start_t, "end_s": t0 + s.end_t}
        for s in flight.segments
    ]


def dense_path(segment: Segment) -> FloatArray:
    """The planned positions of one segment, finely sampled for drawing.

    Args:
        segment: a segment of the flight plan (world frame, SI).

    Returns:
        (n, 3) world positions, m: `PATH_SAMPLES` per ZOH interval of a
        plan, or a hold's start and end.
    """
    if segment.plan is None:
        vel = np.zeros(3) if segment.hold_velocity is None else segment.hold_velocity
        return np.array(
            [segment.hold_position, segment.hold_position + vel * segment.duration]
        )
    p = segment.plan
    tau = np.linspace(0.0, p.tf, PATH_SAMPLES * p.steps + 1)
    return p.sample(tau)[0]
