"""The mission's ``[vehicle]`` against the vehicle flown: the same, or no flight.

A mission is planned for its ``[vehicle]``: mass and thrust limits (or
those of the vehicle file its ``profile`` names). Flown on another vehicle
the plan asks for accelerations the vehicle cannot give, or gives the
wrong ones (the thesis' 19 g plans on a 29 g cf21). So before anything is
sent (`offboard.flight.runner`) the mission must match the vehicle flown
(`offboard.vehicle.model.VehicleModel`):

- the same mass (to a relative 1e-6: the same number written twice);
- its thrust range inside the vehicle's: ``thrust_min`` not below the
  vehicle's, ``thrust_max`` not above it (a mission may keep back more
  than the vehicle needs, never ask for more than it has).

A mismatch is bad input (`MissionError`, exit 2) naming both values.
"""

from __future__ import annotations

import math

from offboard.mission.model import MissionError, VehicleLimits
from offboard.vehicle.file import vehicle_names
from offboard.vehicle.model import VehicleModel

REL_TOL = 1e-6
"""Relative tolerance of the comparisons (the same number, however written)."""


def check_flown_vehicle(limits: VehicleLimits, vehicle: VehicleModel) -> None:
    """Refuse a mission whose ``[vehicle]`` does not fit the vehicle flown.

    Args:
        limits: the mission's ``[vehicle]``.
        vehicle: the vehicle flown.

    Raises:
        MissionError: the first mismatch: the mission's key and value, and
            the vehicle's value (name and file) as the expectation.
    """
    where = f"the vehicle flown, {vehicle.name} ({vehicle.source})"
    how = _remedy(limits, vehicle)
    if not math.isclose(limits.mass, vehicle.mass_kg, rel_tol=REL_TOL):
        raise MissionError("[vehicle].mass", limits.mass,
                           f"the mass of {where}: mass_kg = {vehicle.mass_kg} kg"
                           f"{how}")  # fmt: skip
    if limits.thrust_min < vehicle.thrust_min_n * (1 - REL_TOL):
        raise MissionError("[vehicle].thrust_min", limits.thrust_min,
                           f"at least the thrust_min_n of {where}: "
                           f"{vehicle.thrust_min_n} N{how}")  # fmt: skip
    if limits.thrust_max > vehicle.thrust_max_n * (1 + REL_TOL):
        raise MissionError("[vehicle].thrust_max", limits.thrust_max,
                           f"at most the thrust_max_n of {where}: "
                           f"{vehicle.thrust_max_n} N{how}")  # fmt: skip


def _remedy(limits: VehicleLimits, vehicle: VehicleModel) -> str:
    """What to do about it, for the end of the message."""
    if limits.profile is not None:
        return f" (inherited from profile = {limits.profile!r}: fly it on that vehicle)"
    ref = vehicle.name if vehicle.name in vehicle_names() else vehicle.source
    return (
        f"; fly the mission on its own vehicle (--vehicle), or write "
        f'profile = "{ref}" in its [vehicle] to inherit this one\'s mass '
        f"and thrust limits"
    )
