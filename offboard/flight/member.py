"""What a `Runner` needs to fly one vehicle of a swarm.

The swarm runner (`offboard.swarm.runner`) gives each vehicle's runner its
mission (from the swarm file), its plan (from the joint planner, on the
swarm's shared time grid, instead of planning alone), the common start
gate (`offboard.swarm.start_gate.StartGate`, seen here through the one
method the runner calls) and a tick callback through which it watches
every vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from offboard.flight_plan import FlightPlan
from offboard.mission.model import Mission
from offboard.planning import Plan


class StartGate(Protocol):
    """The common start of a swarm, as one runner's tick sees it."""

    def step(
        self,
        name: str,
        flight: FlightPlan,
        ft: float,
        position_world: np.ndarray,
        clock_rate: float,
    ) -> FlightPlan | None:
        """The flight with its start wait released at flight time ``ft``, or None.

        ``position_world`` is the vehicle's estimate (m), ``clock_rate`` its
        vehicle seconds per wall second.
        """
        ...


TickCallback = Callable[[str, float, str, np.ndarray], None]
"""``(name, t_vehicle_s, segment, est_position_world_m)``, every setpoint tick."""


@dataclass(frozen=True)
class SwarmMember:
    """One vehicle's part in a swarm flight."""

    name: str
    mission: Mission
    mission_plan: Plan
    gate: StartGate
    on_tick: TickCallback | None = None
