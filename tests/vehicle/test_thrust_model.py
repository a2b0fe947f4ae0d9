"""The linear fraction-of-hover thrust model against its closed form; the protocol."""

import math

import numpy as np
import pytest

from offboard.flight_plan import Reference
from offboard.guidance.estimation import Estimate
from offboard.guidance.step import Guidance
from offboard.guidance.thrust_map import load_thrust_map
from offboard.mission.model import VehicleLimits
from offboard.vehicle.thrust_model import LinearThrust, ThrustModel

G = 9.81


@pytest.mark.parametrize("hover", [0.3, 0.5, 0.748])
def test_normalized_thrust_is_hover_times_force_over_weight(hover):
    model = LinearThrust(hover, 0.8)
    for force in np.linspace(0.0, model.full_thrust_n, 9):
        assert model.normalized_from_force(force) == pytest.approx(
            hover * force / (0.8 * G), abs=1e-12
        )
    assert model.normalized_from_force(0.8 * G) == pytest.approx(hover)
    assert model.full_thrust_n == pytest.approx(0.8 * G / hover)


def test_it_stays_in_zero_to_one():
    model = LinearThrust(0.5, 0.8)
    assert model.normalized_from_force(-1.0) == 0.0
    assert model.normalized_from_force(3 * model.full_thrust_n) == 1.0
    assert model.normalized_from_force(math.inf) == 1.0
    with pytest.raises(ValueError, match="force_n is NaN"):
        model.normalized_from_force(math.nan)


def test_a_stronger_vehicle_needs_less_thrust_for_the_same_force():
    model = LinearThrust(0.5, 0.8).scaled(1.25)
    assert model == LinearThrust(0.4, 0.8)
    assert model.normalized_from_force(0.8 * G) == pytest.approx(0.4)


def test_bad_values_are_refused():
    for hover in (0.0, 1.0, math.nan):
        with pytest.raises(ValueError, match="expected 0 < hover < 1"):
            LinearThrust(hover, 0.8)
    with pytest.raises(ValueError, match="mass_kg = -1.0: expected a mass > 0 kg"):
        LinearThrust(0.5, -1.0)
    with pytest.raises(ValueError, match="expected a finite number > 0"):
        LinearThrust(0.5, 0.8).scaled(0.0)


def hover_setpoint_thrust(model: ThrustModel, mass: float) -> float:
    """The guidance step's thrust at a hover on the reference (zero error)."""
    limits = VehicleLimits(mass, 0.2 * mass * G, 2 * mass * G, math.radians(45))
    here, still = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    est = Estimate(0.0, here, still, still + 1e-3, still + 1e-3, 0.0, False, True, 1, 0)
    ref = Reference(here, still, np.array([0.0, 0.0, G]), "mission")
    return Guidance(limits, model).step(0.0, ref, est, 0.0).thrust


def test_the_guidance_step_flies_either_model_through_the_protocol():
    """Hover on the reference: the linear model's hover value, the map's hover."""
    assert hover_setpoint_thrust(LinearThrust(0.45, 0.8), 0.8) == pytest.approx(0.45)
    fitted = load_thrust_map("cf1-2014")
    assert hover_setpoint_thrust(fitted, 0.019) == pytest.approx(
        fitted.normalized_from_force(0.019 * G)
    )
