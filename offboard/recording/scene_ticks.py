"""The 3D scene's per-tick entities: the thrust arrow, the reference, the path.

Sent by the writer with each batch of ticks (world frame, m): the commanded
specific force u as an arrow at the estimate (`THRUST_ARROW_M` per m/s^2),
the reference position as a dot, and the flown path's newest strip (the
batch's estimates, joined to the previous batch's last point).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import rerun as rr

from offboard.recording.paths import COMMANDED, FLOWN, SKY_BLUE, FloatArray

THRUST_ARROW_M = 0.05
"""Length of the drawn thrust arrow per m/s^2 of u, m (hover: 0.49 m)."""
FLOWN_RADIUS_UI = -1.25
"""Line radius of the flown 3D path, ui points (negative: the same on screen
at any framing; the plan is a wider band under it)."""
REFERENCE_RADIUS_UI = -4.0
"""The reference dot's radius, ui points."""


def send_scene(
    rec: rr.RecordingStream,
    index: Callable[[np.ndarray], list],
    ns: np.ndarray,
    est_p: FloatArray,
    ref_p: FloatArray,
    u: FloatArray,
    last_point: FloatArray | None,
) -> FloatArray:
    """Send one batch's arrow, reference dot and path strip.

    Args:
        rec: the recording.
        index: the index columns of vehicle stamps (both timelines).
        ns: the ticks' stamps (n,), vehicle ns.
        est_p: estimates (n, 3), world m.
        ref_p: references (n, 3), world m.
        u: commanded specific forces (n, 3), world m/s^2.
        last_point: the previous batch's last estimate (3,), or None.

    Returns:
        This batch's last estimate (the next strip starts there).
    """
    n = len(ns)
    columns = index(ns)
    rec.send_columns(
        "/world/thrust",
        indexes=columns,
        columns=rr.Arrows3D.columns(
            origins=est_p,
            vectors=THRUST_ARROW_M * u,
            colors=np.tile(COMMANDED, (n, 1)),
        ),
    )
    rec.send_columns(
        "/world/reference",
        indexes=columns,
        columns=rr.Points3D.columns(
            positions=ref_p,
            radii=np.full(n, REFERENCE_RADIUS_UI),
            colors=np.tile(SKY_BLUE, (n, 1)),
        ),
    )
    strip = est_p if last_point is None else np.vstack([last_point, est_p])
    rec.send_columns(
        "/world/flown/path",
        indexes=index(ns[-1:]),
        columns=rr.LineStrips3D.columns(
            strips=[strip], colors=[FLOWN], radii=[FLOWN_RADIUS_UI]
        ),
    )
    return est_p[-1]
