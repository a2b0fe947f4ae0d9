"""``offboard report``: the thesis' figures from a flight recording.

Reads a ``.rrd`` written by `offboard.recording.FlightRecorder` (no flight,
no viewer, no display) and renders PNGs with matplotlib's Agg canvas:

- ``fig_4_2_path.png``: the 3D path, planned and flown, with its
  projections on the xy, xz and yz planes (thesis Figs. 4.2 and 4.7);
- ``fig_4_4_desired.png``: the desired position, velocity and input u
  (with sigma and the thrust bounds) against time (Figs. 4.4 and 4.9);
- ``fig_4_5_position.png``: actual versus desired position per axis, and
  the errors (Figs. 4.5 and 4.10);
- ``fig_4_6_velocity.png``: the same for the velocity (Figs. 4.6 and 4.11).

World frame (x East, y North, z up), SI units; time is flight time, s
since the first segment began. "Desired" is the reference the runner
tracked at each tick (the plan, exactly); "actual" is the estimate it
acted on, and the vehicle's own states where the recording has them.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from offboard.recording.paths import AXES
from offboard.recording.reader import RecordedFlight, read_recording

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FIGURES = (
    "fig_4_2_path.png",
    "fig_4_4_desired.png",
    "fig_4_5_position.png",
    "fig_4_6_velocity.png",
)
DPI = 120
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
DESIRED, ACTUAL, VEHICLE = "tab:green", "tab:red", "tab:orange"


def render_report(rrd_path: str | Path, out_dir: str | Path) -> list[Path]:
    """Render every figure of a recording as PNG into ``out_dir``.

    Args:
        rrd_path: the flight's ``.rrd`` (a killed writer's file works too).
        out_dir: where the PNGs go (created if missing).

    Returns:
        The paths written, in the order of `FIGURES`.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    flight = read_recording(rrd_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    renderers = (_path_figure, _desired_figure, _position_figure, _velocity_figure)
    written = []
    for name, render in zip(FIGURES, renderers, strict=True):
        fig = render(flight)
        FigureCanvasAgg(fig)
        fig.savefig(out / name, dpi=DPI)
        written.append(out / name)
    return written


def _figure(title: str, size: tuple[float, float]) -> Figure:
    """A new Agg-ready figure (no pyplot, no global state)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    fig.suptitle(title)
    return fig


def _start(flight: RecordedFlight) -> float:
    """Flight time zero: the first segment's start, vehicle s."""
    if flight.segments:
        return flight.segments[0].start_s
    for t in (flight.planned_t, flight.flown_t):
        if len(t):
            return float(t[0])
    return 0.0


def _title(flight: RecordedFlight, what: str) -> str:
    """A figure title naming the mission (from the recording's metadata)."""
    mission = flight.metadata.get("mission")
    if not isinstance(mission, str):
        mission = _mission_doc(flight).get("name")
    return f"{what}: {mission}" if isinstance(mission, str) else what


def _mission_doc(flight: RecordedFlight) -> dict:
    """The mission file as a dict ({} if absent or unreadable)."""
    try:
        return tomllib.loads(flight.mission_text)
    except tomllib.TOMLDecodeError:
        return {}


def _thrust_bounds(flight: RecordedFlight) -> tuple[float, float] | None:
    """(rho1, rho2), m/s^2, from the mission file's [vehicle], if present."""
    v = _mission_doc(flight).get("vehicle", {})
    try:
        return v["thrust_min"] / v["mass"], v["thrust_max"] / v["mass"]
    except (KeyError, TypeError, ZeroDivisionError):
        return None


def _shade_mission(ax: Axes, flight: RecordedFlight, t0: float) -> None:
    """Shade the mission segment on a time axis."""
    for s in flight.segments:
        if s.name == "mission":
            ax.axvspan(s.start_s - t0, s.end_s - t0, color="0.92", zorder=0)


# ---- Fig. 4.2: the path ----------------------------------------------------------


def _planned_xyz(flight: RecordedFlight) -> np.ndarray:
    """The planned path, (n, 3), m: densely sampled unless it was replanned."""
    if flight.planned_path and len(flight.planned_path) == len(flight.segments):
        return np.vstack(flight.planned_path)
    return flight.planned_position


def _path_figure(flight: RecordedFlight) -> Figure:
    """3D path and its xy, xz, yz projections, planned and flown."""
    fig = _figure(_title(flight, "Path"), (11, 9))
    planned, flown = _planned_xyz(flight), flight.flown_position
    ax3 = fig.add_subplot(2, 2, 1, projection="3d")
    ax3.plot(*planned.T, color=DESIRED, label="planned")
    if len(flown):
        ax3.plot(*flown.T, color=ACTUAL, linestyle="--", label="flown (estimate)")
    if len(flight.waypoints):
        ax3.scatter(*flight.waypoints.T, color="k", marker="s", label="waypoints")
    for lower, upper in flight.corridors:
        _box_edges(ax3, lower, upper)
    ax3.set_xlabel("x (m)")
    ax3.set_ylabel("y (m)")
    ax3.set_zlabel("z (m)")
    ax3.legend(loc="upper left", fontsize="small")
    for slot, (i, j) in zip((2, 3, 4), ((0, 1), (0, 2), (1, 2)), strict=True):
        _projection(fig.add_subplot(2, 2, slot), flight, planned, flown, i, j)
    return fig


def _box_edges(ax: Axes, lower: np.ndarray, upper: np.ndarray) -> None:
    """The 12 edges of an axis-aligned box on a 3D axes."""
    corners = np.array(
        [
            [x, y, z]
            for x in (lower[0], upper[0])
            for y in (lower[1], upper[1])
            for z in (lower[2], upper[2])
        ]
    )
    for a in range(8):
        for b in range(a + 1, 8):
            if np.count_nonzero(corners[a] != corners[b]) == 1:
                ax.plot(*corners[[a, b]].T, color="tab:blue", alpha=0.3, lw=0.8)


def _projection(
    ax: Axes,
    flight: RecordedFlight,
    planned: np.ndarray,
    flown: np.ndarray,
    i: int,
    j: int,
) -> None:
    """The path projected on the plane of axes ``i`` and ``j``."""
    from matplotlib.patches import Rectangle

    for lower, upper in flight.corridors:
        ax.add_patch(
            Rectangle(
                (lower[i], lower[j]),
                upper[i] - lower[i],
                upper[j] - lower[j],
                color="tab:blue",
                alpha=0.12,
            )
        )
    ax.plot(planned[:, i], planned[:, j], color=DESIRED, label="planned")
    if len(flown):
        ax.plot(flown[:, i], flown[:, j], color=ACTUAL, ls="--", label="flown")
    if len(flight.waypoints):
        ax.scatter(
            flight.waypoints[:, i],
            flight.waypoints[:, j],
            color="k",
            marker="s",
            zorder=3,
        )
    ax.set_xlabel(f"{AXES[i]} (m)")
    ax.set_ylabel(f"{AXES[j]} (m)")
    ax.set_title(f"{AXES[i]}{AXES[j]} plane")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


# ---- Fig. 4.4: desired states and input ----------------------------------------


def _desired_figure(flight: RecordedFlight) -> Figure:
    """Planned position, velocity and input against time."""
    fig = _figure(_title(flight, "Desired states and input"), (10, 9))
    axes = fig.subplots(3, 1, sharex=True)
    t0 = _start(flight)
    t, tu = flight.planned_t - t0, flight.planned_u_t - t0
    for ax, values, label in (
        (axes[0], flight.planned_position, "position (m)"),
        (axes[1], flight.planned_velocity, "velocity (m/s)"),
    ):
        for k, a in enumerate(AXES):
            ax.plot(t, values[:, k], color=AXIS_COLORS[k], label=a)
        ax.set_ylabel(label)
    for k, a in enumerate(AXES):
        axes[2].step(
            tu,
            flight.planned_u[:, k],
            where="post",
            color=AXIS_COLORS[k],
            label=f"u{a}",
        )
    axes[2].step(
        tu,
        np.linalg.norm(flight.planned_u, axis=1),
        where="post",
        color="k",
        label="|u|",
    )
    axes[2].step(
        tu,
        flight.planned_sigma,
        where="post",
        color="tab:purple",
        ls=":",
        label="sigma",
    )
    bounds = _thrust_bounds(flight)
    if bounds is not None:
        for rho in bounds:
            axes[2].axhline(rho, color="0.4", ls="--", lw=0.8)
    axes[2].set_ylabel("input u (m/s^2)")
    axes[2].set_xlabel("flight time (s)")
    for ax in axes:
        _shade_mission(ax, flight, t0)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small", ncol=5)
    return fig


# ---- Figs. 4.5 and 4.6: actual versus desired -----------------------------------


def _tracking_figure(
    flight: RecordedFlight,
    quantity: str,
    unit: str,
    desired: np.ndarray,
    actual: np.ndarray,
    vehicle: tuple[np.ndarray, np.ndarray],
) -> Figure:
    """Per-axis desired and actual, then the errors, against time."""
    fig = _figure(_title(flight, f"Actual versus desired {quantity}"), (10, 10))
    axes = fig.subplots(4, 1, sharex=True)
    t0 = _start(flight)
    t = flight.flown_t - t0
    for k, a in enumerate(AXES):
        ax = axes[k]
        ax.plot(t, desired[:, k], color=DESIRED, label="desired")
        ax.plot(t, actual[:, k], color=ACTUAL, ls="--", label="actual (estimate)")
        if len(vehicle[0]):
            ax.plot(
                vehicle[0] - t0,
                vehicle[1][:, k],
                color=VEHICLE,
                lw=0.8,
                label="vehicle's own",
            )
        ax.set_ylabel(f"{a} ({unit})")
    error = desired - actual
    for k, a in enumerate(AXES):
        axes[3].plot(t, error[:, k], color=AXIS_COLORS[k], label=f"e{a}")
    axes[3].plot(t, np.linalg.norm(error, axis=1), color="k", label="|e|")
    axes[3].set_ylabel(f"error ({unit})")
    axes[3].set_xlabel("flight time (s)")
    for ax in axes:
        _shade_mission(ax, flight, t0)
        ax.grid(True, alpha=0.3)
    for ax in (axes[0], axes[3]):
        ax.legend(loc="best", fontsize="small", ncol=4)
    if not len(t):
        axes[0].set_title("no flight data in the recording")
    return fig


def _position_figure(flight: RecordedFlight) -> Figure:
    """Actual versus desired position (thesis Figs. 4.5, 4.10)."""
    return _tracking_figure(
        flight,
        "position",
        "m",
        flight.reference_position,
        flight.flown_position,
        (flight.vehicle_t, flight.vehicle_position),
    )


def _velocity_figure(flight: RecordedFlight) -> Figure:
    """Actual versus desired velocity (thesis Figs. 4.6, 4.11)."""
    return _tracking_figure(
        flight,
        "velocity",
        "m/s",
        flight.reference_velocity,
        flight.flown_velocity,
        (flight.vehicle_velocity_t, flight.vehicle_velocity),
    )


# ---- command line ----------------------------------------------------------------


def main_report(argv: Sequence[str] | None = None) -> int:
    """``offboard report FLIGHT.rrd [--out DIR]``: print each PNG's path.

    Returns:
        0 on success, 2 if the recording cannot be read.
    """
    parser = argparse.ArgumentParser(
        prog="offboard report", description=__doc__.split("\n")[0]
    )
    parser.add_argument("recording", type=Path, help="the flight's .rrd file")
    parser.add_argument("--out", type=Path, help="output folder (default: beside it)")
    args = parser.parse_args(argv)
    out = args.out if args.out is not None else args.recording.parent
    try:
        paths = render_report(args.recording, out)
    except (OSError, ValueError) as exc:
        print(f"offboard report: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0
