"""The model of a PX4 vehicle, from its own parameters (``--vehicle px4``).

A PX4 vehicle takes normalized thrust and hovers at its ``MPC_THR_HOVER``;
guidance reads that parameter from the vehicle (PARAM_REQUEST_READ,
`offboard.flight.link.vehicle_params`) and flies the linear fraction-of-hover
model (`offboard.vehicle.thrust_model.LinearThrust`) with the mission's
mass and thrust limits: PX4 publishes no mass, and with the linear model
the mass cancels (``F / (m g)`` is the commanded acceleration over g).

The attitude lag comes from the angle loops' proportional gains
``MC_ROLL_P`` and ``MC_PITCH_P`` (rate setpoint per angle error, 1/s):
over a much faster rate loop a P angle loop is first order with time
constant ``1 / P``, and the slower axis sets the lag (PX4's default 6.5/s
gives 0.15 s).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from offboard.vehicle.model import VehicleModel
from offboard.vehicle.thrust_model import LinearThrust

PX4 = "px4"
"""``--vehicle px4``: the model is read from the vehicle."""
HOVER_PARAM = "MPC_THR_HOVER"
"""Normalized thrust at hover (PX4 multicopter position control)."""
GAIN_PARAMS = ("MC_ROLL_P", "MC_PITCH_P")
"""The angle loops' P gains, 1/s (PX4 multicopter attitude control)."""
PX4_PARAMS = (HOVER_PARAM, *GAIN_PARAMS)
"""Every parameter ``--vehicle px4`` reads, in the order asked."""


class Px4ParamError(ValueError):
    """A parameter the vehicle answered cannot be used (name, value, expectation)."""


def px4_vehicle(
    params: Mapping[str, float],
    mass_kg: float,
    thrust_min_n: float,
    thrust_max_n: float,
) -> VehicleModel:
    """The PX4 vehicle of these parameters, with the mission's mass and limits.

    Args:
        params: the values of `PX4_PARAMS` as the vehicle answered them.
        mass_kg: the mission's mass, kg.
        thrust_min_n: the mission's least total thrust, N.
        thrust_max_n: the mission's largest total thrust, N.

    Raises:
        Px4ParamError: a parameter missing, not finite or out of range.
    """
    hover = _param(params, HOVER_PARAM, "a normalized thrust 0 < hover < 1")
    if not 0.0 < hover < 1.0:
        raise Px4ParamError(f"{HOVER_PARAM} = {hover!r}: expected 0 < hover < 1")
    gains = [_param(params, name, "a gain > 0 1/s") for name in GAIN_PARAMS]
    for name, gain in zip(GAIN_PARAMS, gains, strict=True):
        if not gain > 0.0:
            raise Px4ParamError(f"{name} = {gain!r}: expected a gain > 0 1/s")
    values = ", ".join(f"{n} = {params[n]:.4g}" for n in PX4_PARAMS)
    return VehicleModel(
        name=PX4,
        mass_kg=mass_kg,
        thrust_min_n=thrust_min_n,
        thrust_max_n=thrust_max_n,
        thrust=LinearThrust(hover, mass_kg),
        attitude_lag_s=1.0 / min(gains),
        description=f"a PX4 vehicle: {values}; the mission's mass",
        source="the vehicle's parameters",
    )


def _param(params: Mapping[str, float], name: str, expected: str) -> float:
    """The finite value of ``name``, or a `Px4ParamError`."""
    value = params.get(name)
    if value is None or not math.isfinite(value):
        raise Px4ParamError(f"{name} = {value!r}: expected {expected}")
    return float(value)
