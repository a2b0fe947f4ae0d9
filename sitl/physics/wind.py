"""Wind and gusts: an external force on the vehicle, world frame (z up), SI.

Two parts, summed:

- **Steady wind** ``wind_world`` (m/s): acts through linear drag on the
  air-relative velocity, ``F = c (w - v)`` with ``c = drag_n_s_per_m``
  (the CLI's ``--wind-drag``; default 0.01 N s/m, the order of the
  Crazyflie 2's measured rotor drag, Förster 2015). A hovering vehicle in
  a 1 m/s wind feels 0.01 N, half a m/s^2 on 19 g. This is *in addition*
  to the profile's own still-air drag (0 in both shipped profiles).
- **Gusts** (`Gust`): a force in N on ``[t0, t1)`` vehicle seconds,
  whatever the vehicle does (a push, not a wind speed: its effect does not
  depend on a drag coefficient nobody measured for this airframe).

Pure: the force at a time and velocity. `sitl.runner` passes it to
`Vehicle.step` (the rigid body's external-force path), held over each
stepping pass of at most 20 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEFAULT_WIND_DRAG = 0.01
"""Linear drag of the wind, N s/m."""


@dataclass(frozen=True)
class Gust:
    """A constant force ``force_world`` (N, world, z up) from ``t0`` to ``t1`` s."""

    t0: float
    t1: float
    force_world: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not (
            math.isfinite(self.t0) and math.isfinite(self.t1) and self.t0 < self.t1
        ):
            raise ValueError(f"gust t0 = {self.t0}, t1 = {self.t1}: expected t0 < t1 s")
        if not all(math.isfinite(f) for f in self.force_world):
            raise ValueError(f"gust force = {self.force_world}: expected finite N")


@dataclass(frozen=True)
class WindModel:
    """Steady wind plus gusts.

    Attributes:
        wind_world: air velocity, world, m/s.
        drag_n_s_per_m: linear drag coefficient of the wind, N s/m, >= 0.
        gusts: pushes at given times.
    """

    wind_world: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag_n_s_per_m: float = DEFAULT_WIND_DRAG
    gusts: tuple[Gust, ...] = ()

    def __post_init__(self) -> None:
        if not all(math.isfinite(w) for w in self.wind_world):
            raise ValueError(f"wind = {self.wind_world}: expected finite m/s")
        if not (math.isfinite(self.drag_n_s_per_m) and self.drag_n_s_per_m >= 0):
            raise ValueError(f"wind drag = {self.drag_n_s_per_m}: expected >= 0 N s/m")

    @property
    def calm(self) -> bool:
        """No wind and no gusts: the force is always zero."""
        return not any(self.wind_world) and not self.gusts

    def force_world(
        self, t: float, velocity_world: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """The external force at vehicle time ``t`` (s) and velocity (m/s), N."""
        fx = fy = fz = 0.0
        if any(self.wind_world):
            c = self.drag_n_s_per_m
            wx, wy, wz = self.wind_world
            vx, vy, vz = velocity_world
            fx, fy, fz = c * (wx - vx), c * (wy - vy), c * (wz - vz)
        for g in self.gusts:
            if g.t0 <= t < g.t1:
                gx, gy, gz = g.force_world
                fx, fy, fz = fx + gx, fy + gy, fz + gz
        return fx, fy, fz


def add_wind_arguments(p) -> None:
    """Add ``--wind VX VY VZ``, ``--wind-drag C``, ``--gust T0 T1 FX FY FZ``."""
    p.add_argument(
        "--wind",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("VX", "VY", "VZ"),
        help="steady wind, world m/s (z up), through linear drag",
    )
    p.add_argument(
        "--wind-drag",
        type=float,
        default=DEFAULT_WIND_DRAG,
        metavar="C",
        help="the wind's linear drag, N s/m",
    )
    p.add_argument(
        "--gust",
        type=float,
        nargs=5,
        action="append",
        default=[],
        metavar=("T0", "T1", "FX", "FY", "FZ"),
        help="a force in N (world, z up) from T0 to T1 vehicle s; repeatable",
    )
    # fmt: skip


def wind_from_args(a) -> WindModel:
    """The wind model of parsed ``--wind``, ``--wind-drag``, ``--gust`` arguments."""
    gusts = tuple(Gust(g[0], g[1], (g[2], g[3], g[4])) for g in a.gust)
    return WindModel(tuple(a.wind), a.wind_drag, gusts)
