"""The default blueprint of a flight recording: the viewer's layout.

The 3D scene (``/world``) on the left; on the right, tabs of time-series
views over the ``/series`` entities of `offboard.recording.paths` (position,
velocity, tracking, attitude, u) and the ``/metadata`` text documents.
"""

from __future__ import annotations

import rerun.blueprint as rrb

from offboard.recording.paths import AXES, EULER, TIMELINE


def _axis_views(quantity: str, unit: str) -> rrb.Vertical:
    """One time-series view per axis of ``/series/<quantity>``."""
    return rrb.Vertical(
        *(
            rrb.TimeSeriesView(
                name=f"{quantity} {a} ({unit})", origin=f"/series/{quantity}/{a}"
            )
            for a in AXES
        ),
        name=quantity,
    )


def flight_blueprint() -> rrb.Blueprint:
    """The default layout: the 3D scene left, time series in tabs right.

    The time panel follows the newest data: live, the views track the
    flight; opened afterwards, they show it at its end.
    """
    path_so_far = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    scene = rrb.Spatial3DView(
        name="flight", origin="/world", overrides={"/world/flown/path": path_so_far}
    )
    tracking = rrb.Vertical(
        rrb.TimeSeriesView(name="tracking error (m)", origin="/series/error"),
        rrb.TimeSeriesView(name="thrust |u| vs sigma (m/s^2)", origin="/series/thrust"),
        rrb.TimeSeriesView(
            name="thrust (normalized)", origin="/series/thrust_normalized"
        ),
        name="tracking",
    )
    attitude = rrb.Vertical(
        *(
            rrb.TimeSeriesView(name=f"{e} (deg)", origin=f"/series/attitude/{e}")
            for e in EULER
        ),
        name="attitude",
    )
    metadata = rrb.Vertical(
        rrb.TextDocumentView(name="outcome", origin="/metadata/outcome"),
        rrb.TextDocumentView(name="mission", origin="/metadata/mission"),
        rrb.TextDocumentView(name="info", origin="/metadata/info"),
        name="metadata",
    )
    tabs = rrb.Tabs(
        _axis_views("position", "m"),
        _axis_views("velocity", "m/s"),
        tracking,
        attitude,
        _axis_views("u", "m/s^2"),
        metadata,
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, tabs, column_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE, play_state="following"),
        collapse_panels=True,
    )
