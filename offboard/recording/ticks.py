"""One flown guidance tick as the writer buffers it, and its drawn attitude.

World frame, SI units; attitudes arrive as MAVLink's [w, x, y, z] body FRD
-> NED and are drawn and plotted in world/FLU (ZYX Euler angles in degrees,
converted with `protocol.frames`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from offboard.recording.paths import (
    AXES,
    AXIS_COLORS,
    COMMANDED,
    EULER,
    FLOWN,
    GREY,
    VEHICLE,
    FloatArray,
)
from protocol.frames import q_world_flu_from_q_ned_frd
from protocol.quaternion import euler_zyx_from_q


@dataclass(frozen=True)
class Tick:
    """One tick as given to `FlightRecorder.log_tick` (world frame, SI).

    Attributes:
        ns: the tick's stamp, integer vehicle ns (`time_ns`).
        ref_position, ref_velocity: the reference (3,), m and m/s.
        est_position, est_velocity: the estimate (3,), m and m/s.
        u_world: commanded specific force u (3,), m/s^2.
        thrust: MAVLink collective thrust, 0..1.
        q_cmd: commanded attitude [w, x, y, z], body FRD -> NED.
        vehicle_position, vehicle_velocity: the vehicle's own (3,), m and
            m/s, or None.
        q_vehicle: measured attitude [w, x, y, z], FRD -> NED, or None.
        error_m: the tracking error the runner acts on, m.
    """

    ns: int
    ref_position: FloatArray
    ref_velocity: FloatArray
    est_position: FloatArray
    est_velocity: FloatArray
    u_world: FloatArray
    thrust: float
    q_cmd: FloatArray
    vehicle_position: FloatArray | None
    vehicle_velocity: FloatArray | None
    q_vehicle: FloatArray | None
    error_m: float


def vector(value: ArrayLike, n: int = 3) -> FloatArray:
    """``value`` as a float copy of shape (n,) (unit unchanged).

    Raises:
        ValueError: ``value`` does not have n elements.
    """
    return np.array(value, dtype=float).reshape(n)


def optional_vector(value: ArrayLike | None, n: int = 3) -> FloatArray | None:
    """`vector` of ``value``, or None for None (an optional tick field)."""
    return None if value is None else vector(value, n)


def euler_world_deg(q_ned_frd: np.ndarray) -> FloatArray:
    """World/FLU ZYX Euler angles of MAVLink attitudes, deg.

    Args:
        q_ned_frd: attitudes [w, x, y, z], body FRD -> NED, (n, 4).

    Returns:
        (n, 3) roll, pitch, yaw of ``q_world_flu``, deg (yaw from East,
        counter-clockwise).
    """
    q_world = q_world_flu_from_q_ned_frd(np.asarray(q_ned_frd, dtype=float))
    return np.degrees([euler_zyx_from_q(q) for q in q_world.reshape(-1, 4)])


def xyzw_world(q_ned_frd: np.ndarray) -> FloatArray:
    """Unit attitudes body FLU -> world, in rerun's [x, y, z, w] order.

    Args:
        q_ned_frd: attitudes [w, x, y, z], body FRD -> NED, (..., 4).

    Returns:
        (..., 4) normalized ``q_world_flu`` as [x, y, z, w].
    """
    q = q_world_flu_from_q_ned_frd(np.asarray(q_ned_frd, dtype=float))
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return q[..., [1, 2, 3, 0]]


FLOWN_WIDTH, VEHICLE_WIDTH, PLANNED_WIDTH = 1.5, 1.0, 4.0
"""Line widths in the plots, ui points: the plan is a wide translucent band
under the thin flown line, and the vehicle's own a hairline on top."""


def flown_styles() -> list[tuple[str, str, tuple[int, int, int], float]]:
    """(entity, legend name, RGB colour, line width) of every flown series.

    The writer logs them once, statically, as ``SeriesLines``. Each view
    holds one quantity on one axis (its name says which, with the unit),
    so a legend names only the source: planned, estimate, vehicle,
    commanded, measured.
    """
    styles = []
    for q in ("position", "velocity"):
        for a in AXES:
            styles.append((f"/series/{q}/{a}/flown", "estimate", FLOWN, FLOWN_WIDTH))
            styles.append(
                (f"/series/{q}/{a}/vehicle", "vehicle", VEHICLE, VEHICLE_WIDTH)
            )
    for a, color in zip(AXES, AXIS_COLORS, strict=True):
        styles.append((f"/series/u/{a}/commanded", "commanded", COMMANDED, FLOWN_WIDTH))
        styles.append((f"/series/error/{a}", f"{a}", color, FLOWN_WIDTH))
    for e in EULER:
        styles.append(
            (f"/series/attitude/{e}/commanded", "commanded", COMMANDED, FLOWN_WIDTH)
        )
        styles.append(
            (f"/series/attitude/{e}/measured", "measured", VEHICLE, VEHICLE_WIDTH)
        )
    styles.append(("/series/error/norm", "|e| (runner)", GREY, FLOWN_WIDTH))
    styles.append(("/series/thrust/commanded", "|u| commanded", COMMANDED, FLOWN_WIDTH))
    styles.append(
        ("/series/thrust_normalized/commanded", "commanded", COMMANDED, FLOWN_WIDTH)
    )
    return styles
