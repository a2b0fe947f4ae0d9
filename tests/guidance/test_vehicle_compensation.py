"""Drag feed-forward, estimator-lean correction, lead filter: against closed forms.

The lean correction is checked against the emulator's own Mahony estimator.
"""

import math

import numpy as np
import pytest
from vehicle_helpers import hovering

from offboard.guidance.tracking import LEAD_RATIO, LeadFilter
from offboard.guidance.vehicle_compensation import (
    EstimatorLean,
    drag_feedforward,
    ground_effect_gain,
    tilt_world_from_q_ned_frd,
)
from offboard.vehicle.file import load_vehicle
from protocol.frames import GRAVITY_M_S2, q_ned_frd_from_q_world_flu
from protocol.quaternion import q_from_euler_zyx
from sitl.firmware.commander import LegacySetpoint
from sitl.physics.realism import Realism


@pytest.mark.parametrize("height", [0.005, 0.02, 0.05, 0.1, 0.5])
def test_ground_effect_is_cheeseman_bennett(height):
    """1 / (1 - (R / 4 h)^2): 9 % more thrust with the rotors 2 cm up, none at 0.5 m."""
    r = 0.023
    h = max(height, r / 2)
    assert ground_effect_gain(height, r) == pytest.approx(1 / (1 - (r / (4 * h)) ** 2))
    assert ground_effect_gain(height, 0.0) == 1.0
    if height == 0.02:
        assert ground_effect_gain(height, r) == pytest.approx(1.090, abs=1e-3)


def test_drag_feedforward_adds_the_drag_of_the_planned_velocity():
    u = drag_feedforward([0.5, 0.0, 9.81], [1.0, -2.0, 0.5], [0.25, 0.25, 0.3])
    assert u.tolist() == pytest.approx([0.75, -0.5, 9.96])


@pytest.mark.parametrize(("roll", "pitch", "yaw"), [(0.0, 0.1, 0.0), (0.3, 0.0, 1.0),
                                                    (-0.2, 0.15, -2.5)])  # fmt: skip
def test_tilt_is_the_body_up_axis_seen_from_above(roll, pitch, yaw):
    q = q_from_euler_zyx(roll, pitch, yaw)  # world/FLU
    w, x, y, z = q
    up = np.array([2 * (x * z + w * y), 2 * (y * z - w * x)])  # R[:2, 2], FLU z
    assert tilt_world_from_q_ned_frd(q_ned_frd_from_q_world_flu(q)) == pytest.approx(up)


def fly_roll_profile(lean: EstimatorLean | None, seed: int) -> float:
    """Largest true-roll error, deg, flying 6 deg for 2 s then level for 2 s.

    A cf1-2014 with its Mahony estimator (realism ``estimator``), hovering;
    the roll asked for is sent as is, or corrected by ``lean``; ``seed``:
    the IMU's noise and bias.
    """
    vehicle, u = hovering("cf1-2014", realism=Realism(estimator=True), seed=seed)
    for _ in range(200):  # settle: the estimate reaches its bias
        vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        vehicle.step(10)
    if lean is not None:
        q = q_ned_frd_from_q_world_flu(np.array(vehicle.q_world_body_reported))
        lean.set_ground_tilt(tilt_world_from_q_ned_frd(q))
    worst = 0.0
    for k in range(400):
        wanted = math.radians(6.0) if k < 200 else 0.0
        u_world = GRAVITY_M_S2 * np.array([0.0, -math.sin(wanted), math.cos(wanted)])
        if lean is not None:
            vel = np.array(vehicle.velocity_world)
            u_world = lean.correct(k * 0.01, u_world, vel)
        roll_deg = math.degrees(-math.asin(u_world[1] / np.linalg.norm(u_world)))
        vehicle.set_setpoint(LegacySetpoint(roll_deg, 0.0, 0.0, u))
        vehicle.step(10)
        if k % 200 > 100:  # after the attitude loop's own transient
            error = math.degrees(vehicle.euler_world()[0]) - math.degrees(wanted)
            worst = max(worst, abs(error))
    return worst


def test_the_lean_correction_holds_the_true_tilt_of_a_leaning_estimator():
    """The vehicle's true tilt stays the one asked for, corrected.

    Uncorrected, it leans by twoKp / 2 of its tilt per second (notes §14.4):
    4-5 deg after 2 s of 6 deg and 1 s level; the correction keeps it
    within about 1 deg (the IMU noise and bias, seeded: 0.25-1.0).
    """
    k = load_vehicle("cf1-2014").tilt_correction_per_s
    for seed in range(4):
        uncorrected = fly_roll_profile(None, seed)
        corrected = fly_roll_profile(EstimatorLean(k), seed)
        assert uncorrected > 1.5
        assert corrected < 1.2 and corrected < uncorrected / 4


def test_no_lean_rate_is_the_identity():
    lean = EstimatorLean(0.0)
    u = np.array([1.0, -0.5, 9.7])
    for t in range(5):
        assert lean.correct(t, u, np.ones(3)).tolist() == u.tolist()


def test_the_lean_grows_at_its_rate_times_the_tilt():
    lean = EstimatorLean(0.4)
    tilt = 0.05
    u = np.array([math.sin(tilt), 0.0, math.cos(tilt)]) * 9.81
    for k in range(101):
        lean.correct(k * 0.01, u, np.zeros(3))
    # d lean/dt = 0.4 (tilt - lean): lean = tilt (1 - e^(-0.4 t)) after 1 s
    assert lean.lean[0] == pytest.approx(tilt * (1 - math.exp(-0.4)), rel=0.01)


def test_the_lead_filter_step_is_its_closed_form():
    """(tau s + 1) / (a tau s + 1): y = 1 + (1/a - 1) e^(-t / (a tau))."""
    tau, dt = 0.25, 1e-4
    f = LeadFilter([tau, 0.0, tau])
    f.step(np.zeros(3), 0.0)
    for k in range(1, 5001):
        y = f.step(np.ones(3), dt)
        t = k * dt
        closed = 1 + (1 / LEAD_RATIO - 1) * math.exp(-t / (LEAD_RATIO * tau))
        if k in (1, 100, 1000, 5000):
            assert y[0] == pytest.approx(closed, rel=0.01)
            assert y[1] == 1.0  # no lag on that axis: passed through
    with pytest.raises(ValueError, match="lags >= 0"):
        LeadFilter([-1.0, 0.0, 0.0])
