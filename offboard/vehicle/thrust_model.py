"""Force to normalized thrust: the protocol, and the linear fraction-of-hover model.

The guidance step (`offboard.guidance.step`) turns the total thrust it
wants (N) into the normalized collective thrust of SET_ATTITUDE_TARGET
(0 .. 1, `protocol.thrust`) through a `ThrustModel`. Two satisfy it:

- the fitted map of a Crazyflie (`offboard.guidance.thrust_map.ThrustMap`,
  thesis eq. 3.11: force to the legacy thrust command, over 60000);
- `LinearThrust`, what a PX4 vehicle's thrust is taken to be: normalized
  thrust proportional to force, with the vehicle's hover value
  (``MPC_THR_HOVER``) holding its weight::

      thrust = hover_fraction * F / (m g)       clipped to [0, 1]

  (F <= 0 gives 0). With the mission's mass this needs nothing else of the
  vehicle: ``F / (m g)`` is the commanded specific force over g, whatever
  the mass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, Self

from protocol.frames import GRAVITY_M_S2


class ThrustModel(Protocol):
    """What the guidance step needs of a vehicle's thrust."""

    def normalized_from_force(self, force_n: float) -> float:
        """Normalized collective thrust (0 .. 1) for a total thrust in N."""
        ...

    def scaled(self, factor: float) -> Self:
        """The model of a vehicle whose forces are ``factor`` times this one's."""
        ...


@dataclass(frozen=True)
class LinearThrust:
    """Normalized thrust proportional to force: ``hover_fraction`` holds m g.

    Attributes:
        hover_fraction: normalized thrust at hover, in (0, 1) (PX4's
            ``MPC_THR_HOVER``).
        mass_kg: the vehicle's mass, kg (> 0).
    """

    hover_fraction: float
    mass_kg: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.hover_fraction) and 0 < self.hover_fraction < 1):
            raise ValueError(
                f"hover_fraction = {self.hover_fraction!r}: expected 0 < hover < 1"
            )
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ValueError(f"mass_kg = {self.mass_kg!r}: expected a mass > 0 kg")

    @property
    def weight_n(self) -> float:
        """The weight m g, N."""
        return self.mass_kg * GRAVITY_M_S2

    @property
    def full_thrust_n(self) -> float:
        """The force at normalized thrust 1, N (``m g / hover_fraction``)."""
        return self.weight_n / self.hover_fraction

    def normalized_from_force(self, force_n: float) -> float:
        """``hover_fraction F / (m g)`` in [0, 1]; 0 for F <= 0.

        Raises:
            ValueError: ``force_n`` is NaN.
        """
        f = float(force_n)
        if math.isnan(f):
            raise ValueError("force_n is NaN")
        return min(max(self.hover_fraction * f / self.weight_n, 0.0), 1.0)

    def scaled(self, factor: float) -> LinearThrust:
        """Forces ``factor`` times this one's: the hover fraction over ``factor``.

        Raises:
            ValueError: ``factor`` is not a finite number > 0, or the
                hover fraction would leave (0, 1).
        """
        if not (math.isfinite(factor) and factor > 0.0):
            raise ValueError(f"factor = {factor!r}: expected a finite number > 0")
        return LinearThrust(self.hover_fraction / factor, self.mass_kg)
