"""A take-off starts when the vehicle leaves the ground, not when its plan does.

Until the estimate is `LIFT_OFF_M` above the ground, the take-off plan waits
at its start (the runner holds the flight clock) while the thrust efficiency
(the z integral) rises at `SPOOL_RATE_M_S3`: a vehicle weaker than its
thrust model (a thrust-map error, a tired cell) lifts off at its own hover
thrust, and the plan then starts with that thrust learned (it otherwise
climbed away from a vehicle still on the ground: 5 cm behind at 0.5 s). At
most `LIFT_OFF_WAIT_S`.

The battery's voltage counts for guidance from the first one heard after
lift-off (`LiftOff.battery_v`): a cell at rest reads some 0.2 V above its
voltage under the hover's load (`offboard.guidance.battery_sag`).
"""

from __future__ import annotations

import math

from offboard.flight.link.vehicle_state import VehicleState
from offboard.guidance.step import Guidance

LIFT_OFF_M = 0.005
"""The estimate this far above the ground (m) is a lift-off ..."""
LIFT_OFF_WAIT_S = 2.0
"""... waited for at most this long, vehicle s ..."""
SPOOL_RATE_M_S3 = 2.0
"""... while the thrust efficiency rises at this rate, m/s^2 per s (20 % of
gravity in a second)."""


class LiftOff:
    """Whether (and when) the vehicle has left the ground (module docstring).

    A flight that does not start on the ground (a takeover, a mission begun
    in the air) is lifted off from the start.
    """

    def __init__(self) -> None:
        self.lifted = True
        self.t = -math.inf
        """When it lifted off, vehicle s (-inf: before the flight)."""
        self._wait_t0 = 0.0

    def begin(self, t: float) -> None:
        """A take-off from the ground starts at vehicle time ``t`` (s)."""
        self.lifted, self._wait_t0 = False, t

    def step(self, t: float, height_m: float, guidance: Guidance) -> float | None:
        """One tick before lift-off: spool up, or notice the lift-off.

        Args:
            t: vehicle time, s.
            height_m: the estimate's height above the ground, m.
            guidance: whose thrust efficiency spools up while waiting.

        Returns:
            The seconds waited, at the tick the vehicle lifts off (or the
            wait ends); None while it waits or once lifted.
        """
        if self.lifted:
            return None
        waited = t - self._wait_t0
        if height_m < LIFT_OFF_M and waited < LIFT_OFF_WAIT_S:
            guidance.spool_up(t, SPOOL_RATE_M_S3)
            return None
        self.lifted, self.t = True, t
        return waited

    def battery_v(self, state: VehicleState) -> float | None:
        """The cell's voltage if heard since lift-off, V, else None."""
        heard = state.battery_t
        if not self.lifted or heard is None or heard < self.t:
            return None
        return state.battery_v
