"""Seeded random indoor missions on the shipped vehicle profiles, for planner tests.

Random start and final states, waypoints with free components, corridors
with open sides, tilt limits, grids and final times, optionally a
thrust-rate limit; most are feasible, some not.
"""

import numpy as np

from offboard.mission.model import Corridor, Mission, VehicleLimits, Waypoint
from offboard.vehicle.file import load_vehicle

PROFILES = ("cf1-2014", "cf21")
ROOM = (np.array([-2.5, -2.5, 0.0]), np.array([2.5, 2.5, 3.0]))


def limits(profile: str, tilt_deg: float, jerk: float = np.inf) -> VehicleLimits:
    """The planner's limits of a shipped vehicle file."""
    v = load_vehicle(profile)
    return VehicleLimits(
        v.mass_kg, v.thrust_min_n, v.thrust_max_n, np.radians(tilt_deg), jerk
    )


def generated(seed: int, profile: str, jerk: bool = False) -> Mission:
    """A random indoor mission of ``profile`` (most feasible, some not)."""
    rng = np.random.default_rng(seed)
    tf = float(rng.uniform(2.5, 6.0))

    def point() -> np.ndarray:
        return np.array([*rng.uniform(-2.0, 2.0, 2), rng.uniform(0.5, 2.5)])

    waypoints = []
    for _ in range(int(rng.integers(0, 3))):
        wp = point()
        if rng.random() < 0.4:
            wp[int(rng.integers(0, 3))] = np.nan
        waypoints.append(Waypoint(float(rng.uniform(0.2, 0.8)) * tf, wp))
    corridors = []
    for _ in range(int(rng.integers(0, 3))):
        lo = float(rng.uniform(-2.5, -0.5))
        corridors.append(
            Corridor(
                float(rng.uniform(0.1, 0.4)) * tf,
                float(rng.uniform(0.5, 0.9)) * tf,
                np.array([lo, -np.inf, 0.3]),
                np.array([lo + float(rng.uniform(1.5, 4.0)), np.inf, np.inf]),
            )
        )
    return Mission(
        vehicle=limits(profile, float(rng.uniform(25, 60)), 12.0 if jerk else np.inf),
        tf=tf,
        steps=int(rng.integers(8, 60)),
        room_lower=ROOM[0],
        room_upper=ROOM[1],
        start_position=point(),
        start_velocity=rng.uniform(-0.8, 0.8, 3),
        final_position=point(),
        final_velocity=np.zeros(3),
        waypoints=tuple(waypoints),
        corridors=tuple(corridors),
        name=f"generated-{profile}-{seed}",
    )
