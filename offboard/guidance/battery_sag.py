"""A vehicle that does not compensate its battery: the command scaled for its cell.

The 2014 Crazyflie firmware sends its motors a duty cycle, not a thrust
(crazyflie.md §9, "2014: no compensation"): a motor's speed goes as the
duty times the cell's voltage, its thrust as the square of that, so the
same command gives ``(V / V_ref)^2`` of the thrust model's force, where
``V_ref`` is the voltage under load at which the model was measured (the
vehicle file's ``battery_reference_v``). A full cell flies some 6 %
stronger than the model and one near 3.6 V some 18 % weaker; left to the
z integral, that drain is a ramp the integral trails and, near empty,
more than its reach.

`BatterySag` predicts it from the voltage the vehicle reports (MAVLink
``SYS_STATUS.voltage_battery``, CRTP ``pm.vbat``) and gives the factor the
force is multiplied by before the thrust model, so the integral is left
with the model's own error. The voltage is low-passed (`FILTER_S`): the
telemetry comes at 1-10 Hz and a step of the factor at each sample would
kick the height; the firmwares that compensate filter theirs too (CF2:
0.1 s). Voltages outside `PLAUSIBLE` of ``V_ref`` are not believed (a
sensor fault must not double the thrust): the last good filtered value is
kept. The factor engages `ENGAGE_S` after the first voltage believed, on
the filtered value of the readings since (not on one reading alone).
"""

from __future__ import annotations

import math

FILTER_S = 0.2
"""Time constant of the voltage's low-pass filter, s."""
PLAUSIBLE = (0.6, 1.2)
"""The voltages believed, as shares of the reference voltage."""
ENGAGE_S = 0.5
"""The factor leaves 1 this long after the first voltage believed, s."""


class BatterySag:
    """The thrust factor of an uncompensated cell (module docstring).

    Args:
        reference_v: the voltage under load at which the thrust model holds,
            V; 0: the vehicle compensates its battery itself (factor 1).
    """

    def __init__(self, reference_v: float = 0.0) -> None:
        self.reference_v = reference_v
        self.voltage_v: float | None = None
        """The filtered voltage, V (None before the first believed sample)."""
        self._t = 0.0  # when the filter last moved, vehicle s
        self._first_t = 0.0  # when the first voltage was believed, vehicle s
        self.engaged = False
        """The factor is in use (`ENGAGE_S` after the first voltage)."""

    def update(self, t: float, voltage_v: float | None) -> bool:
        """Take the voltage last reported at vehicle time ``t`` (s); None: none yet.

        Returns:
            True at the update the factor engages (it leaves 1).
        """
        if self.reference_v <= 0.0 or voltage_v is None:
            return False
        low, high = PLAUSIBLE
        if not (
            math.isfinite(voltage_v)
            and low * self.reference_v <= voltage_v <= high * self.reference_v
        ):
            return False
        if self.voltage_v is None:
            self.voltage_v, self._t, self._first_t = voltage_v, t, t
        else:
            a = 1.0 - math.exp(-max(t - self._t, 0.0) / FILTER_S)
            self.voltage_v += a * (voltage_v - self.voltage_v)
            self._t = t
        if self.engaged or t - self._first_t < ENGAGE_S:
            return False
        self.engaged = True
        return True

    def force_factor(self) -> float:
        """What the force asked for is multiplied by before the thrust model.

        ``(V_ref / V)^2``: a sagging cell gets a larger command for the same
        force; 1 without a reference, or before the factor engages.
        """
        if not self.engaged or self.voltage_v is None:  # engaged: a voltage known
            return 1.0
        return (self.reference_v / self.voltage_v) ** 2
