"""Thrust -> motor command on the vehicle as its realism effects make it.

The emulator's own tools that turn a force into a command -- the HOLD / LAND
position controller (`sitl.px4.autopilot`) and the hover parameter
``MPC_THR_HOVER`` (`sitl.px4.params`) -- must invert the command -> thrust
path the vehicle really has, not the profile's ideal map, or the vehicle's
own hover is not level and its LAND sinks or climbs. In steady state
(motor lag settled, the firmware's voltage low-pass at the supply) one
motor's thrust for a command u is, by the effects on
(`sitl.physics.realism`):

- ideal (neither ``thrust`` nor ``battery``): the profile's map F_map(u)
  (`sitl.firmware.thrust_map`);
- ``thrust`` on a profile with ``[realism.thrust_compensation]`` (cf21):
  the firmware's battery-compensated line F = u / 65535 · THRUST_MAX, whatever
  the charge (`sitl.firmware.battery_compensation`; it saturates only when
  the cell cannot supply the motor voltage, and is 0 below THRUST_MIN);
- ``battery`` otherwise (cf1-2014, whose firmware does not compensate, or
  cf21 without ``thrust``): F_map(u) · (V / V_ref)^2, with V the cell's
  terminal voltage under that load at its present charge,
  V = OCV(soc) - R (I_base + I_hover · (F / F_hover)^(3/2))
  (`sitl.physics.battery`; four equal motors).

The inverse is exact for the first two and closed form for the third (V is
a function of the asked thrust F, not of the command). Ground effect and
rotor drag are not inverted: they are forces of the flight, not of the
command (free air, at rest). Thrusts N per motor, commands counts, V volts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.firmware.battery_compensation import PWM_MAX
from sitl.firmware.thrust_map import command_for_thrust, thrust_function
from sitl.physics.battery import open_circuit_v
from sitl.physics.realism import Realism
from sitl.profile import Profile


@dataclass(frozen=True)
class VehicleThrust:
    """One vehicle's steady command <-> thrust (see the module docstring).

    Attributes:
        profile: the vehicle.
        realism: the effects on.
        soc: the cell's present state of charge, 0 ... 1; None without the
            ``battery`` effect (a constant supply at the map's reference).
    """

    profile: Profile
    realism: Realism
    soc: float | None = None

    @classmethod
    def of(cls, vehicle) -> VehicleThrust:
        """The thrust model of a `sitl.vehicle.Vehicle` as it is now."""
        return cls(vehicle.profile, vehicle.realism, vehicle.battery_remaining)

    @property
    def compensated(self) -> bool:
        """The firmware compensates the battery (``thrust`` on, cf21)."""
        return self.realism.thrust and self.profile.realism.compensation is not None

    def supply_v(self, thrust_per_motor_n: float) -> float:
        """The cell's terminal voltage with four motors at this thrust (N), V.

        Without the ``battery`` effect: the map's reference voltage (the
        emulator's constant supply).
        """
        bat = self.profile.realism.battery
        if self.soc is None:
            return bat.map_reference_v
        ratio = max(thrust_per_motor_n, 0.0) / (self.profile.weight_n / 4.0)
        current = bat.base_current_a + bat.hover_current_a * ratio * math.sqrt(ratio)
        return open_circuit_v(bat, self.soc) - bat.internal_resistance_ohm * current

    def command_for(self, thrust_per_motor_n: float) -> float:
        """The command giving one motor ``thrust_per_motor_n`` (N), counts.

        A float (not rounded), clipped to [0, command_max]: a thrust the
        motor cannot give asks for its most. Compensated, a thrust below
        THRUST_MIN gets its line's command, which the firmware stops.
        """
        f = max(float(thrust_per_motor_n), 0.0)
        u_max = float(self.profile.thrust_map.command_max)
        if self.compensated:
            comp = self.profile.realism.compensation
            return min(f / comp.thrust_max_n * PWM_MAX, u_max)
        if self.soc is not None:
            ref = self.profile.realism.battery.map_reference_v
            v = max(self.supply_v(f), 1e-3)
            f = f * (ref / v) ** 2
        tm = self.profile.thrust_map
        f_max = thrust_function(tm)(u_max)
        return u_max if f >= f_max else command_for_thrust(tm, f)

    def hover_command(self) -> float:
        """The equal-motor command whose four thrusts balance the weight, counts."""
        return self.command_for(self.profile.weight_n / 4.0)
