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

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from offboard.recording.layout.framing import Camera, fit_camera
from offboard.recording.paths import AXES, EULER, TIMELINE, FloatArray

SEGMENTS_PATH = "/flight/segment"
"""The segments lane: a StateChange at each segment's start (its name)."""
SUMMARY_PATH = "/metadata/summary"
"""The summary panel: Markdown with the rounded numbers."""
LANE_SHARE = 0.11
"""The segments lane's share of a tab's height (a readable strip)."""
ERROR_HEADROOM = 1.25
"""The error plot spans this times the mission segment's largest error."""


@dataclass(frozen=True)
class LayoutFacts:
    """What the default layout is fitted to (world frame, m; vehicle ns).

    Attributes:
        framed: the points (n, 3) the 3D view is fitted to (the flown path,
            else the planned one; `offboard.recording.layout.framing`), or None
            for the viewer's own framing.
        mission_ns: (start, end) of the mission segment, vehicle ns, or None.
        error_max_m: the largest tracking error in the mission segment, m,
            or None (the plot then scales itself).
        legends: plot origin -> legend corner, for the plots that show
            one (`offboard.recording.layout.plot_marks`), or None: each tab's
            first plot, top left.
        live: the recording is being written (the views follow the newest
            data) rather than closed (it plays from take-off).
    """

    framed: FloatArray | None = None
    mission_ns: tuple[int, int] | None = None
    error_max_m: float | None = None
    live: bool = True
    legends: Mapping[str, str] | None = None


def orbital_eye(camera: Camera) -> rrb.EyeControls3D:
    """The blueprint's orbital eye of a fitted `Camera` (z up)."""
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=camera.position,
        look_target=camera.target,
        eye_up=[0.0, 0.0, 1.0],
    )


def _scene(facts: LayoutFacts) -> rrb.Spatial3DView:
    """The 3D view: framed on the flight; the flown path up to the cursor."""
    path_so_far = rrb.VisibleTimeRanges(
        timeline=TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    eye = None if facts.framed is None else orbital_eye(fit_camera(facts.framed))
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


XYZ_KEY = "x red, y green, z blue"
"""The colour key of the error and reference plots (`AXIS_COLORS`)."""

PlotTab = tuple[str, tuple[tuple[str, str], ...], bool]
"""A tab of plots: its name, its (origin, title) plots, whether they share
one legend (the same series on each)."""


def _axis_plots(quantity: str, unit: str) -> tuple[tuple[str, str], ...]:
    return tuple((f"/series/{quantity}/{a}", f"{quantity} {a} ({unit})") for a in AXES)


PLOT_TABS: tuple[PlotTab, ...] = (
    ("position", _axis_plots("position", "m"), True),
    ("velocity", _axis_plots("velocity", "m/s"), True),
    (
        "tracking",
        (
            (
                "/series/error",
                f"tracking error, reference - estimate (m): {XYZ_KEY}, |e| grey",
            ),
            ("/flight/reference/position", f"reference position (m): {XYZ_KEY}"),
            ("/series/thrust", "thrust |u| and sigma (m/s^2)"),
        ),
        False,
    ),
    (
        "attitude",
        tuple((f"/series/attitude/{e}", f"{e} (deg, world FLU)") for e in EULER),
        True,
    ),
    (
        "u",
        (
            *_axis_plots("u", "m/s^2"),
            ("/series/thrust_normalized", "thrust, MAVLink 0..1 (-)"),
        ),
        False,
    ),
)
"""The tabs of time-series views, on vehicle time, each under the lane."""


TALL_PLOTS = {"/series/error": 2.0}
"""Plots with a larger share of their tab's height than the others' 1 (the
error plot: taller, so that its fixed range gets labelled ticks)."""


def height_shares() -> dict[str, float]:
    """Each plot's share of its tab's plot height (0..1)."""
    shares = {}
    for _, plots, _ in PLOT_TABS:
        weights = [TALL_PLOTS.get(o, 1.0) for o, _ in plots]
        for (origin, _), w in zip(plots, weights, strict=True):
            shares[origin] = w / sum(weights)
    return shares


def plot_origins() -> list[str]:
    """Every time-series view's origin, in tab order."""
    return [origin for _, plots, _ in PLOT_TABS for origin, _ in plots]


def legend_tabs() -> list[tuple[list[str], bool]]:
    """Per tab: the origins of the plots that may show a legend, shared or not.

    The u tab shares one legend among u x, y, z; its thrust plot (one
    series, named in its title) shows none, nor do the error and reference
    plots (their colour key, `XYZ_KEY`, is in their titles: a legend of
    five lines covers their data wherever it goes).
    """
    silent = (
        "/series/thrust_normalized",
        "/flight/reference/position",
        "/series/error",
    )
    tabs = []
    for name, plots, shared in PLOT_TABS:
        origins = [o for o, _ in plots if o not in silent]
        tabs.append((origins, shared or name == "u"))
    return tabs


def default_legends() -> dict[str, str]:
    """Legend corners without the flight's data: each tab's first plot."""
    return {origins[0]: "LeftTop" for origins, _ in legend_tabs()}


def error_range(error_max_m: float | None) -> tuple[float, float] | None:
    """The error plot's fixed range (-top, top), m, or None (it scales itself).

    ``top`` is the smallest of 1 to 6 or 10 times a power of ten at or above the
    mission segment's largest error with `ERROR_HEADROOM` (at least 1 mm):
    the viewer labels its axis at powers of ten only, 20 points apart at
    the least, so that the (tall) error plot gets labelled ticks (0.047 m
    gives 0.06 m, labelled every 0.01 m).
    """
    if error_max_m is None or not np.isfinite(error_max_m):
        return None
    need = max(ERROR_HEADROOM * error_max_m, 0.001)
    decade = 10.0 ** np.floor(np.log10(need))
    steps = (1, 2, 3, 4, 5, 6, 10)
    top = next(k * decade for k in steps if k * decade >= need * (1 - 1e-12))
    return (-float(top), float(top))


def _plot(origin: str, title: str, facts: LayoutFacts) -> rrb.TimeSeriesView:
    """One time-series view on the global time axis; its legend where placed."""
    legends = default_legends() if facts.legends is None else facts.legends
    axis_y = None
    if origin == "/series/error" and error_range(facts.error_max_m) is not None:
        axis_y = rrb.ScalarAxis(range=error_range(facts.error_max_m), zoom_lock=False)
    return rrb.TimeSeriesView(
        name=title,
        origin=origin,
        plot_legend=rrb.PlotLegend(
            corner=legends.get(origin, "LeftTop"), visible=origin in legends
        ),
        axis_x=rrb.TimeAxis(link="LinkToGlobal"),
        axis_y=axis_y,
    )


def _tab(tab: PlotTab, facts: LayoutFacts) -> rrb.Vertical:
    """A tab: the segments lane over its plots."""
    name, plots, _ = tab
    weights = [TALL_PLOTS.get(origin, 1.0) for origin, _ in plots]
    lane = LANE_SHARE / (1 - LANE_SHARE) * sum(weights)
    return rrb.Vertical(
        _lane(),
        *[_plot(origin, title, facts) for origin, title in plots],
        row_shares=[lane, *weights],
        name=name,
    )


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
    tabs = rrb.Tabs(*[_tab(tab, facts) for tab in PLOT_TABS], _metadata_tab())
    return rrb.Blueprint(
        rrb.Horizontal(left, tabs, column_shares=[3, 2]),
        time_panel(facts),
        collapse_panels=True,
    )
