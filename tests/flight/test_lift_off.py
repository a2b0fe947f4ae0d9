"""The take-off waits for the vehicle to leave the ground; the battery counts then."""

import math

import numpy as np
import pytest

import offboard
from offboard.flight.lift_off import (
    LIFT_OFF_M,
    LIFT_OFF_WAIT_S,
    SPOOL_RATE_M_S3,
    LiftOff,
)
from offboard.flight.link.vehicle_state import VehicleState
from offboard.guidance.step import Guidance
from offboard.guidance.thrust_map import load_thrust_map


def guidance() -> Guidance:
    vehicle = offboard.load_mission("table_4_2").vehicle
    return Guidance(vehicle, load_thrust_map("cf1-2014"))


def test_a_flight_begun_in_the_air_is_lifted_off_from_the_start():
    lift = LiftOff()
    assert lift.lifted and lift.t == -math.inf
    assert lift.step(1.0, 0.0, guidance()) is None


def test_on_the_ground_the_thrust_efficiency_spools_until_it_lifts():
    """0.5 s on the ground at SPOOL_RATE: the z integral rose by 1 m/s^2."""
    lift, g = LiftOff(), guidance()
    lift.begin(10.0)
    for k in range(51):
        assert lift.step(10.0 + 0.01 * k, 0.0, g) is None
    assert g.tracker.integral[2] == pytest.approx(0.5 * SPOOL_RATE_M_S3, rel=1e-6)
    waited = lift.step(10.6, LIFT_OFF_M, g)
    assert waited == pytest.approx(0.6) and lift.lifted and lift.t == 10.6
    assert lift.step(10.61, LIFT_OFF_M, g) is None  # once


def test_a_vehicle_that_never_lifts_ends_the_wait():
    lift, g = LiftOff(), guidance()
    lift.begin(0.0)
    assert lift.step(LIFT_OFF_WAIT_S - 0.01, 0.0, g) is None
    assert lift.step(LIFT_OFF_WAIT_S, 0.0, g) == pytest.approx(LIFT_OFF_WAIT_S)


def test_the_battery_counts_from_the_first_voltage_heard_in_the_air():
    state, lift, g = VehicleState(system_id=1), LiftOff(), guidance()
    state.battery_v, state.battery_t = 4.18, 9.5  # at rest, before the take-off
    assert lift.battery_v(state) == 4.18  # no take-off from the ground: believed
    lift.begin(10.0)
    assert lift.battery_v(state) is None  # waiting on the ground
    lift.step(10.3, 0.01, g)
    assert lift.battery_v(state) is None  # heard before the lift-off
    state.battery_v, state.battery_t = 3.97, 10.4
    assert lift.battery_v(state) == 3.97
    np.testing.assert_allclose(g.tracker.integral[:2], 0.0)
