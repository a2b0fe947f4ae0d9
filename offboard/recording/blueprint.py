"""The default blueprint of a flight recording: the viewer's layout.

Left: the 3D scene (``/world``) framed on the flight, and under it the
summary panel (``/metadata/summary``). Right: tabs of time-series views
over the ``/series`` entities of `offboard.recording.paths` (position,
velocity, tracking, attitude, u), each tab topped by the segments lane
(``/flight/segment``, a state timeline on the same vehicle-time axis), and
the ``/metadata`` documents. One timeline everywhere: vehicle time, s.

What the layout knows of the flight comes in `LayoutFacts`: the volume to
frame, the mission segment's span (selected on the timeline, so its
boundaries show there) and the largest tracking error in it (the error
plot's scale). A recording opened live has only the mission's facts; the
file written when the recorder closes has the flown ones
(`offboard.recording.compaction`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from offboard.recording.paths import AXES, EULER, TIMELINE, FloatArray

SEGMENTS_PATH = "/flight/segment"
"""The segments lane: a StateChange at each segment's start (its name)."""
SUMMARY_PATH = "/metadata/summary"
"""The summary panel: Markdown with the rounded numbers."""
EYE_DIRECTION = np.array([-0.45, -1.0, 0.75])
"""Where the camera sits from the framed volume's centre (world, unnormalized):
south-south-west and above, so x runs left to right and z up."""
FIELD_OF_VIEW_RAD = np.radians(55.0)
"""The viewer's vertical field of view, rad (for the framing distance)."""
FRAMING_MARGIN = 1.1
"""The eye this much farther than a tight fit, so the room shows around."""
LANE_SHARE = 0.11
"""The segments lane's share of a tab's height (a readable strip)."""
MIN_FRAMED_M = 0.6
"""Smallest framed extent, m (a hover still shows the vehicle in context)."""
ERROR_HEADROOM = 1.25
"""The error plot spans this times the mission segment's largest error."""


@dataclass(frozen=True)
class LayoutFacts:
    """What the default layout is fitted to (world frame, m; vehicle ns).

    Attributes:
        lower, upper: corners (3,) of the volume to frame (the flown path,
            else the planned one), or None for the viewer's own framing.
        mission_ns: (start, end) of the mission segment, vehicle ns, or None.
        error_max_m: the largest tracking error in the mission segment, m,
            or None (the plot then scales itself).
        live: the recording is being written (the views follow the newest
            data) rather than closed (it plays from take-off).
    """

    lower: FloatArray | None = None
    upper: FloatArray | None = None
    mission_ns: tuple[int, int] | None = None
    error_max_m: float | None = None
    live: bool = True


def framing_eye(lower: FloatArray, upper: FloatArray) -> tuple[FloatArray, FloatArray]:
    """A camera that fits a box in the view.

    Args:
        lower: the box's lower corner (3,), world m.
        upper: the box's upper corner (3,), world m.

    Returns:
        (eye position, look target), world m: the target is the box's
        centre, the eye along `EYE_DIRECTION` at the distance where the
        box's bounding sphere fills the vertical field of view.
    """
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    centre = (lower + upper) / 2
    radius = max(float(np.linalg.norm(upper - lower)) / 2, MIN_FRAMED_M / 2)
    distance = FRAMING_MARGIN * radius / np.sin(FIELD_OF_VIEW_RAD / 2)
    direction = EYE_DIRECTION / np.linalg.norm(EYE_DIRECTION)
    return centre + distance * direction, centre


def _scene(facts: LayoutFacts) -> rrb.Spatial3DView:
    """The 3D view: framed on the flight; the flown path up to the cursor."""
    path_so_far = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    eye = None
    if facts.lower is not None and facts.upper is not None:
        position, target = framing_eye(facts.lower, facts.upper)
        eye = rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=position,
            look_target=target,
            eye_up=[0.0, 0.0, 1.0],
        )
    return rrb.Spatial3DView(
        name="flight (world ENU, m)",
        origin="/world",
        overrides={"/world/flown/path": path_so_far},
        eye_controls=eye,
        line_grid=rrb.LineGrid3D(visible=True, spacing=0.5),
    )


def _lane() -> rrb.StateTimelineView:
    """The segments lane (take-off, mission, hold, land, ...) on vehicle time."""
    return rrb.StateTimelineView(name="segments", origin=SEGMENTS_PATH)


def _plot(
    name: str,
    origin: str,
    legend: bool,
    axis_y: rrb.ScalarAxis | None = None,
    corner: str = "LeftTop",
) -> rrb.TimeSeriesView:
    """One time-series view; only the first of a tab shows its legend.

    The legend sits in ``corner``, where the flight leaves the plot empty
    (before take-off the series are flat at their start values).
    """
    return rrb.TimeSeriesView(
        name=name,
        origin=origin,
        plot_legend=rrb.PlotLegend(corner=corner, visible=legend),
        axis_x=rrb.TimeAxis(link="LinkToGlobal"),
        axis_y=axis_y,
    )


def _tab(name: str, plots: list[rrb.TimeSeriesView]) -> rrb.Vertical:
    """A tab: the segments lane over its plots."""
    lane = LANE_SHARE / (1 - LANE_SHARE) * len(plots)
    return rrb.Vertical(
        _lane(), *plots, row_shares=[lane] + [1] * len(plots), name=name
    )


def _axis_tab(quantity: str, unit: str) -> rrb.Vertical:
    """One time-series view per axis of ``/series/<quantity>``."""
    plots = [
        _plot(f"{quantity} {a} ({unit})", f"/series/{quantity}/{a}", legend=(i == 0))
        for i, a in enumerate(AXES)
    ]
    return _tab(quantity, plots)


def _tracking_tab(facts: LayoutFacts) -> rrb.Vertical:
    """Tracking error (scaled on the mission segment), reference and thrust."""
    error_axis = None
    if facts.error_max_m is not None and np.isfinite(facts.error_max_m):
        top = max(ERROR_HEADROOM * facts.error_max_m, 0.005)
        error_axis = rrb.ScalarAxis(range=(-top, top), zoom_lock=False)
    plots = [
        _plot(
            "tracking error, reference - estimate (m)",
            "/series/error",
            True,
            error_axis,
            "LeftBottom",
        ),
        _plot("reference position (m)", "/flight/reference/position", True),
        _plot(
            "thrust |u| and sigma (m/s^2)", "/series/thrust", True, None, "LeftBottom"
        ),
        _plot("thrust, MAVLink 0..1 (-)", "/series/thrust_normalized", False),
    ]
    return _tab("tracking", plots)


def _attitude_tab() -> rrb.Vertical:
    plots = [
        _plot(f"{e} (deg, world FLU)", f"/series/attitude/{e}", legend=(i == 0))
        for i, e in enumerate(EULER)
    ]
    return _tab("attitude", plots)


def _metadata_tab() -> rrb.Tabs:
    return rrb.Tabs(
        rrb.TextDocumentView(name="outcome", origin="/metadata/outcome"),
        rrb.TextDocumentView(name="segments", origin="/metadata/segments"),
        rrb.TextDocumentView(name="planner and vehicle", origin="/metadata/info"),
        rrb.TextDocumentView(name="mission file", origin="/metadata/mission"),
        name="metadata",
    )


def time_panel(facts: LayoutFacts) -> rrb.TimePanel:
    """The time panel: vehicle time; the mission segment selected.

    Live, it follows the newest data; a closed file plays from take-off and
    then loops over the mission segment (its selection on the timeline).
    """
    selection = None
    if facts.mission_ns is not None:
        selection = rr.encodings.AbsoluteTimeRange(
            min=int(facts.mission_ns[0]), max=int(facts.mission_ns[1])
        )
    return rrb.TimePanel(
        timeline=TIMELINE,
        play_state="following" if facts.live else "playing",
        loop_mode="selection" if selection is not None and not facts.live else "off",
        time_selection=selection,
        state="collapsed",
    )


def flight_blueprint(facts: LayoutFacts | None = None) -> rrb.Blueprint:
    """The default layout of a flight recording (see the module docstring).

    Args:
        facts: what to fit the layout to; None: the viewer's own framing
            and scales, following the newest data.

    Returns:
        The blueprint, stored in the ``.rrd`` and sent to a live viewer.
    """
    facts = LayoutFacts() if facts is None else facts
    left = rrb.Vertical(
        _scene(facts),
        rrb.TextDocumentView(name="summary", origin=SUMMARY_PATH),
        row_shares=[3, 1],
    )
    tabs = rrb.Tabs(
        _axis_tab("position", "m"),
        _axis_tab("velocity", "m/s"),
        _tracking_tab(facts),
        _attitude_tab(),
        _axis_tab("u", "m/s^2"),
        _metadata_tab(),
    )
    return rrb.Blueprint(
        rrb.Horizontal(left, tabs, column_shares=[3, 2]),
        time_panel(facts),
        collapse_panels=True,
    )
