"""What a `Runner` needs to fly one vehicle of a swarm.

The swarm runner (`offboard.swarm.runner`) gives each vehicle's runner its
mission (from the swarm file), its plan (from the joint planner, on the
swarm's shared time grid, instead of planning alone), the common
`StartGate`, and a tick callback through which it watches every vehicle.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission
from offboard.planning import Plan
from offboard.swarm.start_gate import StartGate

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
