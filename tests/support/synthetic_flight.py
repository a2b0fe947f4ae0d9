"""A synthetic table_4_2 flight written to a recording, for the recording tests.

The flight follows the real plan (take-off, mission, hold, landing from the
ground at ``GROUND``); the estimate is the reference plus a wobble, so the
error plots have something to show. No SITL, no runner: what the tests
check is the file's layout and marks, not the flying.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from offboard import load_mission, plan
from offboard.flight_plan import FlightPlan, build_flight
from offboard.recording import FlightRecorder

GROUND = np.array([-1.0, -1.0, 0.0])
"""Where the synthetic flight takes off and lands, world, m."""

Wobble = Callable[[int], np.ndarray]
"""The estimate's offset from the reference at tick k, world, m, (3,)."""


def table_4_2_flight() -> FlightPlan:
    """Table 4.2's flight plan from `GROUND` (the real planner)."""
    mission = load_mission("table_4_2")
    return build_flight(mission, plan(mission), GROUND)


def circle_wobble(k: int) -> np.ndarray:
    """A 1 cm horizontal wobble (incommensurate periods, 9 and 7 ticks)."""
    return 0.01 * np.array([np.sin(k / 9), np.cos(k / 7), 0.0])


def write_synthetic_flight(
    path: Path,
    flight: FlightPlan,
    t0: float,
    summary: dict,
    metadata: dict,
    *,
    mission_text: str = "",
    wobble: Wobble = circle_wobble,
    drain_every: int | None = 25,
    with_vehicle: bool = False,
    **recorder_options,
) -> FlightRecorder:
    """Record ``flight`` from vehicle time ``t0`` at 100 Hz and close the file.

    Args:
        path: the ``.rrd`` to write.
        flight: what is flown (`table_4_2_flight`).
        t0: the flight's start, vehicle s.
        summary: the outcome logged at the end.
        metadata: the mission's metadata (e.g. ``{"planner": {...}}``).
        mission_text: the mission file's text, as the runner logs it.
        wobble: the estimate's offset from the reference per tick.
        drain_every: hand a batch to the writer every this many ticks, as
            the flush thread does (None: leave it to the recorder).
        with_vehicle: also log the vehicle's own position and attitude.
        recorder_options: passed to `FlightRecorder` (``compact``, ...).
    """
    rec = FlightRecorder(path, **recorder_options)
    rec.log_mission(load_mission("table_4_2"), mission_text, metadata)
    rec.log_flight_plan(flight, t0)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for k, t in enumerate(t0 + np.arange(0.0, flight.duration, 0.01)):
        ref = flight.reference(t - t0)
        est = ref.position + wobble(k)
        vehicle = (
            {"vehicle_position": est, "vehicle_velocity": ref.velocity,
             "q_ned_frd_vehicle": q}
            if with_vehicle else {}
        )  # fmt: skip
        rec.log_tick(
            t,
            ref_position=ref.position,
            ref_velocity=ref.velocity,
            est_position=est,
            est_velocity=ref.velocity,
            setpoint_u_world=ref.u,
            thrust_normalized=0.5,
            q_ned_frd_cmd=q,
            error_m=float(np.linalg.norm(ref.position - est)),
            **vehicle,
        )
        if drain_every is not None and k % drain_every == 0:
            rec.drain()
    rec.log_outcome(summary)
    rec.close()
    return rec
