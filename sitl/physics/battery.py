"""A 1S LiPo under the motors' load (realism effect ``battery``).

The cell's state is its state of charge ``soc`` (0 ... 1). Each update of
``dt`` seconds with the motors' thrusts F_i:

- current I = base + hover_current · (1/4) Σ (F_i / F_hover)^(3/2), A: the
  electronics plus the motors, whose power goes as thrust^(3/2) (momentum
  theory, P = T^(3/2) / sqrt(2 rho A)) at a roughly constant supply voltage,
  scaled so that hover draws ``hover_current_a``;
- charge: soc -= I dt / (3600 · capacity_Ah) (coulomb counting), floored at 0;
- terminal voltage V = OCV(soc) - R I: the open-circuit curve (linear between
  the profile's points) minus the sag across the internal resistance.

Parameters and their sources: the profile's ``[realism.battery]``
(`sitl.profile_realism.BatteryParams`). Units SI (A, V, s), capacity in mAh.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

from sitl.profile_realism import BatteryParams


def open_circuit_v(params: BatteryParams, soc: float) -> float:
    """Open-circuit voltage at state of charge ``soc`` (clipped to the table), V."""
    xs, ys = params.soc, params.open_circuit_v
    if soc <= xs[0]:
        return ys[0]
    if soc >= xs[-1]:
        return ys[-1]
    i = bisect.bisect_right(xs, soc) - 1
    return ys[i] + (ys[i + 1] - ys[i]) * (soc - xs[i]) / (xs[i + 1] - xs[i])


class Battery:
    """One cell: its charge, the current drawn and the terminal voltage.

    Attributes:
        soc: state of charge, 0 ... 1.
        current_a: current of the last update, A.
        voltage_v: terminal voltage after the last update, V.
    """

    __slots__ = ("params", "hover_n", "k_motor", "charge_per_as", "soc",
                 "current_a", "voltage_v")  # fmt: skip

    def __init__(self, params: BatteryParams, hover_thrust_per_motor_n: float):
        """A cell at ``params.initial_soc``, no load.

        Args:
            params: the profile's cell.
            hover_thrust_per_motor_n: one motor's thrust at hover, N (weight/4).
        """
        self.params = params
        self.hover_n = hover_thrust_per_motor_n
        self.k_motor = 0.25 * params.hover_current_a
        self.charge_per_as = 1.0 / (3.6 * params.capacity_mah)  # soc per A·s
        self.soc = params.initial_soc
        self.current_a = params.base_current_a
        self.voltage_v = self._terminal_v()

    def load_current_a(self, thrusts_n: Sequence[float]) -> float:
        """Current drawn with the motors at ``thrusts_n`` (N each), A."""
        h = self.hover_n
        sqrt = math.sqrt
        motors = 0.0
        for f in thrusts_n:
            if f > 0.0:
                r = f / h
                motors += r * sqrt(r)
        return self.params.base_current_a + self.k_motor * motors

    def update(self, thrusts_n: Sequence[float], dt: float) -> float:
        """Draw the load of ``thrusts_n`` for ``dt`` s; the terminal voltage, V."""
        i = self.current_a = self.load_current_a(thrusts_n)
        soc = self.soc - i * dt * self.charge_per_as
        self.soc = soc if soc > 0.0 else 0.0
        self.voltage_v = self._terminal_v()
        return self.voltage_v

    @property
    def open_circuit_v(self) -> float:
        """Open-circuit voltage at the current charge, V."""
        return open_circuit_v(self.params, self.soc)

    def _terminal_v(self) -> float:
        v = open_circuit_v(self.params, self.soc)
        return v - self.params.internal_resistance_ohm * self.current_a
