"""Motor command -> PWM -> thrust through the supply voltage (``thrust``, ``battery``).

Two paths, per motor, with the supply's terminal voltage ``v_bat`` (V):

- **Compensated** (current firmware, ``[realism.thrust_compensation]``;
  crazyflie.md §9): the command is read as a thrust F = cmd/65535 ·
  THRUST_MAX; below THRUST_MIN the motor gets 0; otherwise the motor
  voltage v that gives F on the cubic F(v) = c0 + c1 v + c2 v^2 + c3 v^3
  is found and PWM = int(65535 · v / v_filtered), capped at 65535, with
  v_filtered the firmware's low-pass of the supply voltage (gain b per 1 kHz
  tick, from ``filter_start_v`` at boot). The motor then sees
  PWM/65535 · v_bat and gives F(that). While v_filtered equals v_bat and the
  cell can supply v, the thrust is exactly cmd/65535 · THRUST_MAX: linear,
  whatever the charge; it saturates when v_bat is too low.
- **Uncompensated** (FW-2014): PWM = cmd; the profile's map F_map(cmd) holds
  at ``map_reference_v`` and scales with (v_bat / map_reference_v)^2 (thrust
  ~ rotor speed^2 ~ motor voltage^2, the motor voltage being PWM · v_bat as the
  2015 Bitcraze investigation assumed). Against the 2.1+ cubic this ratio is
  within 1 % at hover between 4.2 V and 3.7 V.
"""

from __future__ import annotations

from sitl.firmware.thrust_map import ThrustFunction
from sitl.profile_realism import ThrustCompensation

PWM_MAX = 65535
"""Largest PWM ratio, counts."""

_TABLE_POINTS = 512


class CompensatedThrust:
    """The firmware's battery compensation and the motors' response to it.

    Attributes:
        v_filtered: the firmware's low-passed supply voltage, V.
    """

    __slots__ = ("c", "f_per_count", "f_min", "gain", "v_filtered", "_v_table",
                 "_table_scale", "_v_of_command")  # fmt: skip

    def __init__(self, params: ThrustCompensation, main_hz: int):
        """Set up at boot (the low-pass at ``filter_start_v``).

        Args:
            params: the profile's compensation.
            main_hz: the stabilizer rate, Hz (the low-pass is per 1 kHz tick).
        """
        self.c = params.voltage_thrust_n
        self.f_per_count = params.thrust_max_n / PWM_MAX
        self.f_min = params.thrust_min_n
        self.gain = 1.0 - (1.0 - params.filter_gain) ** (1000 // main_hz)
        self.v_filtered = params.filter_start_v
        fmax = params.thrust_max_n
        self._table_scale = (_TABLE_POINTS - 1) / fmax
        self._v_table = [self._invert(fmax * k / (_TABLE_POINTS - 1), 2.0)
                         for k in range(_TABLE_POINTS)]  # fmt: skip
        self._v_of_command: dict[int, float] = {}  # at most 65536 entries

    def thrust_of_voltage(self, v: float) -> float:
        """One motor's thrust at motor voltage ``v`` (V), N (0 below the root)."""
        c0, c1, c2, c3 = self.c
        f = c0 + v * (c1 + v * (c2 + v * c3))
        return f if f > 0.0 else 0.0

    def _invert(self, f: float, v: float) -> float:
        """Newton on F(v) = f from ``v`` (the cubic is increasing everywhere)."""
        c0, c1, c2, c3 = self.c
        for _ in range(30):
            g = c0 + v * (c1 + v * (c2 + v * c3)) - f
            v -= g / (c1 + v * (2.0 * c2 + 3.0 * v * c3))
            if abs(g) < 1e-15:
                break
        return v

    def motor_voltage_for(self, thrust_n: float) -> float:
        """The motor voltage giving ``thrust_n`` (N) on the cubic, V."""
        x = thrust_n * self._table_scale
        i = int(x)
        tab = self._v_table
        if i >= _TABLE_POINTS - 1:
            v = tab[-1]
        else:
            v = tab[i] + (tab[i + 1] - tab[i]) * (x - i)
        c0, c1, c2, c3 = self.c  # one Newton step from the table
        g = c0 + v * (c1 + v * (c2 + v * c3)) - thrust_n
        return v - g / (c1 + v * (2.0 * c2 + 3.0 * v * c3))

    def filter(self, v_measured: float) -> None:
        """One stabilizer tick of the firmware's supply-voltage low-pass."""
        self.v_filtered += self.gain * (v_measured - self.v_filtered)

    def pwm(self, command: int) -> int:
        """The PWM ratio the firmware sends for a motor command, counts."""
        f = command * self.f_per_count
        if f < self.f_min:
            return 0
        p = int(PWM_MAX * self.motor_voltage_for(f) / self.v_filtered)
        return p if p < PWM_MAX else PWM_MAX

    def thrust_n(self, command: int, v_bat: float) -> float:
        """Steady-state thrust of one motor for ``command`` at supply ``v_bat``, N.

        `pwm` and `thrust_of_voltage` in one (the hot path): the motor voltage
        of a command depends on nothing else, so it is computed once per
        command (`motor_voltage_for`, the same arithmetic) and kept.
        """
        v = self._v_of_command.get(command)
        if v is None:
            f = command * self.f_per_count
            v = self.motor_voltage_for(f) if f >= self.f_min else 0.0
            self._v_of_command[command] = v
        if v == 0.0:
            return 0.0
        p = int(PWM_MAX * v / self.v_filtered)
        v = (p if p < PWM_MAX else PWM_MAX) * v_bat / PWM_MAX
        c0, c1, c2, c3 = self.c
        f = c0 + v * (c1 + v * (c2 + v * c3))
        return f if f > 0.0 else 0.0


class UncompensatedThrust:
    """FW-2014: the profile's map scaled by (v_bat / reference)^2."""

    __slots__ = ("f", "inv_ref2")

    def __init__(self, thrust_function: ThrustFunction, reference_v: float):
        """``thrust_function`` holds at supply ``reference_v`` (V)."""
        self.f = thrust_function
        self.inv_ref2 = 1.0 / (reference_v * reference_v)

    def thrust_n(self, command: int, v_bat: float) -> float:
        """Steady-state thrust of one motor for ``command`` at supply ``v_bat``, N."""
        return self.f(command) * v_bat * v_bat * self.inv_ref2
