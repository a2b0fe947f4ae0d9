"""The swarm figure: every vehicle's planned and flown path seen from above.

One PNG with two panels: the plan view (x, y; planned dashed, flown solid,
start and goal marked, the closest approach drawn as a segment between the
two vehicles) and the separation over time (the closest pair at each
instant) against the required minimum.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from offboard.swarm.separation import SwarmPaths

FIGURE = "swarm_plan_view.png"
DPI = 120
COLORS = ("tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple",
          "tab:cyan", "tab:brown", "tab:gray")  # fmt: skip


def _closest(paths: SwarmPaths) -> tuple[str, str, float, np.ndarray, np.ndarray]:
    """The closest approach during the missions: names, distance, two points."""
    best = (paths.names[0], paths.names[0], np.inf, np.zeros(3), np.zeros(3))
    for i, a in enumerate(paths.names):
        for b in paths.names[i + 1 :]:
            ta, pa = paths.flown[a]
            tb, pb = paths.flown[b]
            if len(ta) < 2 or len(tb) < 2:
                continue  # a vehicle that never flew
            tp = paths.planned[a][0]
            grid = np.linspace(tp[0], tp[-1], 400)
            qa = np.stack([np.interp(grid, ta, pa[:, k]) for k in range(3)], 1)
            qb = np.stack([np.interp(grid, tb, pb[:, k]) for k in range(3)], 1)
            d = np.linalg.norm(qa - qb, axis=1)
            k = int(np.argmin(d))
            if d[k] < best[2]:
                best = (a, b, float(d[k]), qa[k], qb[k])
    return best


def render_swarm_figure(
    paths: SwarmPaths, required_m: float, out_dir: str | Path, title: str
) -> Path:
    """Write `FIGURE` into ``out_dir``; its path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5), layout="constrained")
    FigureCanvasAgg(fig)
    fig.suptitle(title)
    top, sep = fig.subplots(1, 2, width_ratios=(1.1, 1))
    for k, name in enumerate(paths.names):
        c = COLORS[k % len(COLORS)]
        _, planned = paths.planned[name]
        t, flown = paths.flown[name]
        top.plot(
            planned[:, 0], planned[:, 1], "--", color=c, lw=1, label=f"{name} plan"
        )
        top.plot(flown[:, 0], flown[:, 1], "-", color=c, lw=1.5, label=f"{name} flown")
        top.plot(*planned[0, :2], "o", color=c)
        top.plot(*planned[-1, :2], "*", color=c, ms=10)
    a, b, d, pa, pb = _closest(paths)
    if np.isfinite(d):
        top.plot([pa[0], pb[0]], [pa[1], pb[1]], "k-", lw=2)
        top.annotate(f"closest {a}-{b}: {d:.3f} m", pa[:2], xytext=(8, 8),
                     textcoords="offset points")  # fmt: skip
    top.set(xlabel="x [m]", ylabel="y [m]", title="plan view (o start, * goal)")
    top.set_aspect("equal")
    top.grid(alpha=0.3)
    top.legend(fontsize=7, ncol=2)
    t, dmin = paths.separation
    sep.plot(t, dmin, "k-", label="closest pair, flown")
    sep.axhline(required_m, color="tab:red", ls="--", label=f"required {required_m} m")
    sep.set(xlabel="time from the swarm start [s]", ylabel="separation [m]",
            title="minimum separation")  # fmt: skip
    sep.grid(alpha=0.3)
    sep.legend()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / FIGURE, dpi=DPI)
    return out / FIGURE
