"""A swarm flight's recording: every vehicle under ``/vehicles/<name>``.

World frame (x East, y North, z up), m; one timeline, ``mission_time``
(as in each vehicle's flight file), in seconds from the swarm's mission
start (the common clock), stamped with `time_ns`.
Every vehicle has its own colour (`SWARM_COLORS`, colour-blind safe): its
plan a wide translucent band, its flown path a thin line over it, its
position a labelled dot. The closest pair of the mission window is drawn
as a line between the two at that instant (``/world/closest``) and marked
on the separation plot (``/series/separation/closest``), beside the flown
minimum separation and the required one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from offboard.recording.layout.blueprint import orbital_eye
from offboard.recording.layout.framing import box_corners, fit_camera
from offboard.recording.paths import (
    BLUE,
    GREEN,
    GREY,
    MISSION_TIMELINE,
    ORANGE,
    PURPLE,
    SKY_BLUE,
    VERMILLION,
    YELLOW,
    FloatArray,
    json_document,
    time_column,
    time_ns,
)
from offboard.recording.scene import boxes

SWARM_COLORS = (BLUE, ORANGE, GREEN, PURPLE, SKY_BLUE, VERMILLION, YELLOW, GREY)
"""One colour per vehicle, in the swarm file's order (repeating)."""
SUMMARY_PATH = "/metadata/summary"
"""The swarm's summary panel (Markdown)."""


def swarm_vehicle_path(name: str, part: str) -> str:
    """Entity path of one vehicle's ``part`` in a swarm recording."""
    return f"/vehicles/{name}/{part}"


def record_swarm(
    path: str | Path,
    paths: Any,
    room: tuple[FloatArray, FloatArray],
    required_separation_m: float,
    summary: Mapping[str, object],
    application_id: str = "lcvx-offboard-swarm",
) -> Path:
    """Write a swarm flight's recording: every vehicle under ``/vehicles/<name>``.

    Entities: ``/world/room`` (Boxes3D); per vehicle
    ``/vehicles/<name>/plan`` and ``/vehicles/<name>/flown`` (LineStrips3D,
    static) and ``/vehicles/<name>/position`` (Points3D on the
    ``mission_time`` timeline); ``/series/separation/flown`` and
    ``/series/separation/required`` (Scalars, m); ``/metadata/outcome``
    (TextDocument, the JSON summary).
    Time is seconds from the swarm's mission start (the common clock).

    Args:
        path: the ``.rrd`` to write (overwritten).
        paths: an `offboard.swarm.separation.SwarmPaths`.
        room: lower and upper corner of the room, world m.
        required_separation_m: the swarm's minimum separation, m.
        summary: the swarm summary (JSON-ready).
        application_id: the recording's application id.

    Returns:
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application_id)
    rec.set_sinks(rr.FileSink(str(path)))
    rec.send_blueprint(swarm_blueprint(paths, room))
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    lower, upper = (np.asarray(c, float) for c in room)
    centers, half = boxes(lower, upper)
    rec.log(
        "/world/room",
        rr.Boxes3D(centers=[centers], half_sizes=[half], colors=[(*GREY, 110)]),
        static=True,
    )
    for k, name in enumerate(paths.names):
        color = SWARM_COLORS[k % len(SWARM_COLORS)]
        _, planned = paths.planned[name]
        t, flown = paths.flown[name]
        rec.log(
            swarm_vehicle_path(name, "plan"),
            rr.LineStrips3D([planned], colors=[(*color, 110)], radii=-4.0),
            static=True,
        )
        rec.log(
            swarm_vehicle_path(name, "flown"),
            rr.LineStrips3D([flown], colors=[color], radii=-1.25),
            static=True,
        )
        if len(t):
            rec.send_columns(
                swarm_vehicle_path(name, "position"),
                indexes=[time_column(time_ns(t), MISSION_TIMELINE)],
                columns=rr.Points3D.columns(positions=flown),
            )
            rec.log(  # the dot's look, once: size, colour and name
                swarm_vehicle_path(name, "position"),
                rr.Points3D.from_fields(radii=[0.046], colors=[color], labels=[name]),
                static=True,
            )
    t, dmin = paths.separation
    _log_separation_styles(rec)
    if len(t):
        rec.send_columns(
            "/series/separation/flown",
            indexes=[time_column(time_ns(t), MISSION_TIMELINE)],
            columns=rr.Scalars.columns(scalars=dmin),
        )
        ends = time_ns(np.array([t[0], t[-1]]))
        rec.send_columns(
            "/series/separation/required",
            indexes=[time_column(ends, MISSION_TIMELINE)],
            columns=rr.Scalars.columns(scalars=np.full(2, required_separation_m)),
        )
    closest = closest_pair(paths, summary)
    if closest is not None:
        _log_closest(rec, closest)
    rec.log("/metadata/outcome", *json_document(summary), static=True)
    rec.log(
        SUMMARY_PATH,
        rr.TextDocument(swarm_markdown(summary, closest), media_type="text/markdown"),
        static=True,
    )
    rec.flush()
    rec.disconnect()
    return path


def _log_separation_styles(rec: rr.RecordingStream) -> None:
    """Names, colours and widths of the separation series (static)."""
    rec.log(
        "/series/separation/flown",
        rr.SeriesLines(
            names=["closest distance, any pair"], colors=[BLUE], widths=[2.0]
        ),
        static=True,
    )
    rec.log(
        "/series/separation/required",
        rr.SeriesLines(names=["required"], colors=[VERMILLION], widths=[1.0]),
        static=True,
    )
    rec.log(
        "/series/separation/closest",
        rr.SeriesPoints(names=["closest pair"], colors=[YELLOW], marker_sizes=[6.0]),
        static=True,
    )


def _position_at(t: np.ndarray, p: np.ndarray, at_s: float) -> FloatArray | None:
    """A flown position (3,) interpolated at ``at_s``, or None outside the track."""
    if len(t) < 2 or not t[0] <= at_s <= t[-1]:
        return None
    return np.array([np.interp(at_s, t, p[:, k]) for k in range(3)])


def closest_pair(paths: Any, summary: Mapping[str, object]) -> dict | None:
    """The mission window's closest pair as the summary gives it, where they were.

    Returns:
        ``{"pair", "at_s", "min_m", "positions" (2, 3) world m}``, or None
        when the summary names no pair or a track does not cover the time.
    """
    sep = summary.get("separation")
    window = sep.get("mission") if isinstance(sep, Mapping) else None
    if not isinstance(window, Mapping) or not window.get("pair"):
        return None
    pair = [str(n) for n in window["pair"]]  # type: ignore[union-attr]
    at_s, min_m = (
        float(window.get("at_s", math.nan)),
        float(window.get("min_m", math.nan)),
    )
    if not math.isfinite(at_s) or any(n not in paths.flown for n in pair):
        return None
    where = [_position_at(*paths.flown[n], at_s) for n in pair]
    if any(w is None for w in where):
        return None
    return {"pair": pair, "at_s": at_s, "min_m": min_m, "positions": np.array(where)}


def _log_closest(rec: rr.RecordingStream, closest: dict) -> None:
    """The closest pair: a line in 3D, a marker on the separation plot.

    The line has no label: the two vehicles' labels and the summary name it.
    """
    rec.log(
        "/world/closest",
        rr.LineStrips3D([closest["positions"]], colors=[YELLOW], radii=-2.0),
        static=True,
    )
    rec.send_columns(
        "/series/separation/closest",
        indexes=[time_column(time_ns([closest["at_s"]]), MISSION_TIMELINE)],
        columns=rr.Scalars.columns(scalars=np.array([closest["min_m"]])),
    )


def swarm_markdown(summary: Mapping[str, object], closest: dict | None) -> str:
    """The swarm's summary panel: outcome, separations, per-vehicle tracking."""

    def mm(x: object) -> str:
        try:
            v = 1e3 * float(x)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            return "-"
        return f"{v:.1f}" if math.isfinite(v) else "-"

    ok = summary.get("outcome") or (
        "completed" if summary.get("completed") else "failed"
    )
    reason = str(summary.get("reason") or "")
    lines = [
        f"**{summary.get('swarm', 'swarm')}: {ok}**"
        + (f" ({reason})" if reason else ""),
        "",
    ]
    lines.append(
        f"- separation flown {mm(summary.get('min_separation_flown_m'))} mm, "
        f"required {mm(summary.get('min_separation_required_m'))} mm"
    )
    if closest is not None:
        a, b = closest["pair"]
        lines.append(f"- closest pair {a}-{b} at t = {closest['at_s']:.2f} s")
    rms = summary.get("tracking_rms_m")
    if isinstance(rms, Mapping):
        per = ", ".join(f"{n} {mm(v)}" for n, v in rms.items())
        lines.append(f"- tracking RMS (mm): {per}")
    lines += ["", "_each vehicle its colour: plan a wide band, flown a thin line_"]
    return "\n".join(lines)


def swarm_blueprint(paths: Any, room: tuple) -> rrb.Blueprint:
    """The swarm layout: 3D framed on the flown paths and summary; separation.

    Args:
        paths: the `offboard.swarm.separation.SwarmPaths` recorded.
        room: the room's (lower, upper) corners, world m (the framing when
            nothing was flown).
    """
    tracks = [p for _, p in paths.flown.values() if len(p)]
    framed = np.vstack(tracks) if tracks else box_corners(*room)
    scene = rrb.Spatial3DView(
        name="swarm (world ENU, m)",
        origin="/",
        contents=["/world/**", "/vehicles/**"],
        eye_controls=orbital_eye(fit_camera(framed)),
    )
    left = rrb.Vertical(
        scene,
        rrb.TextDocumentView(name="summary", origin=SUMMARY_PATH),
        row_shares=[4, 1],
    )
    right = rrb.Vertical(
        rrb.TimeSeriesView(
            name="separation, closest pair (m)",
            origin="/series/separation",
            plot_legend=rrb.PlotLegend(corner="RightBottom"),
        ),
        rrb.TextDocumentView(name="outcome", origin="/metadata/outcome"),
        row_shares=[3, 2],
    )
    return rrb.Blueprint(
        rrb.Horizontal(left, right, column_shares=[3, 2]),
        rrb.TimePanel(
            timeline=MISSION_TIMELINE, play_state="playing", state="collapsed"
        ),
        collapse_panels=True,
    )
