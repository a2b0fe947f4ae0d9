"""The onboard attitude estimator and its IMU (realism ``estimator``).

Mahony's filter against its closed forms: a tilt error decays as
e^(-t twoKp/2) (2.5 s with the firmware's twoKp = 0.8), and a sustained
drag-free acceleration pulls the estimate toward level at twoKp/2 of the tilt
per second (crazyflie.md §14.4: about 0.4 x the tilt per second); the IMU's
noise has the spread of its density; a vehicle hovers on its estimate, and
its attitude telemetry is that estimate.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from sitl.firmware.attitude_estimator import MahonyEstimator
from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.thrust_map import hover_command
from sitl.physics.imu import Imu
from sitl.physics.realism import Realism
from sitl.profile import load_profile
from sitl.px4.server import VehicleServer
from sitl.vehicle import Vehicle


def q_roll(deg: float) -> tuple[float, float, float, float]:
    h = math.radians(deg) / 2
    return (math.cos(h), math.sin(h), 0.0, 0.0)


@pytest.mark.parametrize("name", ["cf1-2014", "cf21"])
def test_tilt_error_decays_with_twokp_over_two(name):
    est = load_profile(name).realism.estimator
    f = MahonyEstimator(est.two_kp, 0.0, est.rate_hz, q_roll(5.0))
    tau = 2.0 / est.two_kp  # 2.5 s
    for _ in range(round(tau * est.rate_hz)):
        f.update((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))  # level, at rest
    roll = f.euler_deg()[0]
    assert roll == pytest.approx(5.0 * math.exp(-1.0), rel=0.01)


def test_sustained_acceleration_pulls_the_estimate_level():
    """10° of true tilt, specific force along body z (drag-free): ~0.4 x tilt per s."""
    est = load_profile("cf1-2014").realism.estimator
    f = MahonyEstimator(est.two_kp, est.two_ki, est.rate_hz, q_roll(10.0))
    for _ in range(est.rate_hz // 10):  # 0.1 s
        f.update((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    rate = (10.0 - f.euler_deg()[0]) / 0.1 / 10.0  # per second, of the tilt
    assert rate == pytest.approx(0.4, abs=0.02)


def test_the_integral_absorbs_a_gyro_bias():
    """A constant gyro bias b leaves a steady tilt error of 0 once I = -b."""
    f = MahonyEstimator(0.8, 0.2, 250, q_roll(0.0))
    for _ in range(250 * 120):
        f.update((0.01, 0.0, 0.0), (0.0, 0.0, 1.0))
    assert f.ix == pytest.approx(-0.01, rel=0.02)
    assert abs(f.euler_deg()[0]) < 0.02


def test_imu_noise_and_bias():
    p = load_profile("cf21").realism.imu
    imu = Imu(p, 1000, random.Random(4))
    g = np.array([imu.gyro((0.0, 0.0, 0.0)) for _ in range(20000)])
    a = np.array([imu.accelerometer((0.0, 0.0, 1.0)) for _ in range(20000)])
    sigma_g = p.gyro_noise_deg_s_rt_hz * math.sqrt(500)
    assert g.std(axis=0) == pytest.approx([sigma_g] * 3, rel=0.03)
    assert np.abs(g.mean(axis=0) - imu.gyro_bias).max() < 4 * sigma_g / math.sqrt(2e4)
    assert max(map(abs, imu.gyro_bias)) <= p.gyro_bias_deg_s
    assert a.std(axis=0) == pytest.approx([p.acc_noise_g_rt_hz * math.sqrt(500)] * 3,
                                          rel=0.03)  # fmt: skip
    assert max(map(abs, imu.acc_bias)) <= p.acc_bias_g


@pytest.mark.parametrize("name", ["cf1-2014", "cf21"])
def test_hover_on_the_estimate_and_report_it(name):
    p = load_profile(name)
    v = Vehicle(p, (0.0, 0.0, 1.0), seed=2, realism=Realism(estimator=True))
    u = round(hover_command(p))
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    for _ in range(500):
        v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        v.step(10)
    roll, pitch, _ = (math.degrees(a) for a in v.euler_world())
    assert abs(roll) < 2.0 and abs(pitch) < 2.0  # flies on the estimate
    assert v.q_world_body_reported != v.q_world_body
    s = VehicleServer(v).snapshot(v.t)
    assert tuple(s.q_world_flu) == v.q_world_body_reported
    assert tuple(s.omega_flu) == v.gyro_body_filtered
    ideal = Vehicle(p, (0.0, 0.0, 1.0))
    assert ideal.q_world_body_reported == ideal.q_world_body
