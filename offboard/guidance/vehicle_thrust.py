"""A vehicle model's force-to-thrust conversion, ready for the guidance step.

`offboard.vehicle.model.VehicleModel` names its thrust model: a fitted map
file (loaded here, `offboard.guidance.thrust_map`) or the linear
fraction-of-hover model (`offboard.vehicle.thrust_model.LinearThrust`,
used as it is). Either is a `ThrustModel`.
"""

from __future__ import annotations

from offboard.guidance.thrust_map import load_thrust_map
from offboard.vehicle.model import FittedMap, VehicleModel
from offboard.vehicle.thrust_model import ThrustModel


def thrust_model(vehicle: VehicleModel, scale: float = 1.0) -> ThrustModel:
    """The vehicle's thrust model, for forces ``scale`` times the nominal.

    Args:
        vehicle: the vehicle flown.
        scale: force ratio of the vehicle to its model (> 0; 1.05: the
            motors are believed 5 % stronger than the model says).

    Raises:
        ThrustMapError: the map file cannot be read (file, key, value).
        ValueError: ``scale`` is not a finite number > 0.
    """
    spec = vehicle.thrust
    model: ThrustModel = (
        load_thrust_map(spec.path) if isinstance(spec, FittedMap) else spec
    )
    return model.scaled(scale)
