"""SITL physics: rigid body, motor lag, ground, thrust map, mixer signs, profiles."""

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest
from vehicle_helpers import fly, hovering

from protocol.frames import GRAVITY_M_S2
from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.mixer import mix_plus_2014, mix_x_legacy, motor_layout
from sitl.firmware.thrust_map import (
    command_for_thrust,
    hover_command,
    thrust_function,
    yaw_torque_n_m,
)
from sitl.physics.dynamics import RigidBody
from sitl.profile import ProfileError, load_profile, profile_names
from sitl.vehicle import Vehicle

PROFILES = ["cf1-2014", "cf21"]


def body_of(name: str, tau: float | None = None) -> RigidBody:
    profile = load_profile(name)
    air = profile.airframe
    return RigidBody(
        air,
        motor_layout(air.configuration, air.arm_m),
        profile.thrust_map.torque_per_thrust_m,
        profile.motor_time_constant_s if tau is None else tau,
    )


# -- profiles -----------------------------------------------------------------


def test_shipped_profiles_load():
    """Both shipped profiles load by name, with the brief's key numbers."""
    assert profile_names() == PROFILES
    cf1, cf21 = (load_profile(n) for n in PROFILES)
    assert cf1.airframe.mass_kg == 0.019 and cf1.airframe.configuration == "plus"
    assert cf1.rates.main_hz == 500 and cf1.rates.attitude_hz == 250
    assert cf1.controller.yaw_angle is None and cf1.controller.d_term == "error"
    assert cf1.commander.thrust_min == 10001 and not cf1.commander.thrust_lock
    assert cf1.thrust_map.table_thrust_n[-1] == pytest.approx(0.279 / 4)
    assert cf21.airframe.mass_kg == 0.029 and cf21.airframe.configuration == "x"
    assert cf21.rates.main_hz == 1000 and cf21.rates.rate_hz == 500
    assert cf21.controller.roll_rate.kd == 2.5 and cf21.controller.yaw_angle.kd == 0.35
    assert cf21.commander.thrust_min == 1000 and cf21.commander.thrust_lock


def test_profile_errors_name_file_key_value_and_expectation(tmp_path):
    """A bad value, an unknown key and an unknown name each give a precise error."""
    text = (resources.files("sitl") / "profiles" / "cf21.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("mass_kg = 0.029", "mass_kg = -1.0"))
    with pytest.raises(ProfileError, match=r"bad.toml: \[airframe\].mass_kg = -1.0: "):
        load_profile(bad)
    bad.write_text(text.replace("kp = 250.0", "kp = 250.0\nkq = 1.0", 1))
    with pytest.raises(ProfileError, match=r"\[controller.roll_rate\].kq .*known key"):
        load_profile(bad)
    with pytest.raises(ProfileError, match="cf1-2014, cf21"):
        load_profile("cf3")


# -- rigid body ---------------------------------------------------------------


def test_free_fall_is_exact_then_rests_on_the_ground():
    """Motors off from 10 m: z = 10 - g t^2/2 to 1e-9, then z = 0 for good."""
    vehicle = Vehicle(load_profile("cf21"), (0.0, 0.0, 10.0))
    t_ground = math.sqrt(2 * 10.0 / GRAVITY_M_S2)
    while vehicle.t + Vehicle.DT < t_ground:
        vehicle.step()
        t = vehicle.t
        assert vehicle.position_world[2] == pytest.approx(
            10.0 - 0.5 * GRAVITY_M_S2 * t * t, abs=1e-9
        )
        assert vehicle.velocity_world[2] == pytest.approx(-GRAVITY_M_S2 * t, abs=1e-9)
        assert vehicle.position_world[:2] == (0.0, 0.0)
        assert vehicle.specific_force_body_g == pytest.approx((0, 0, 0), abs=1e-12)
    assert not vehicle.landed
    for _ in range(2000):
        vehicle.step()
        assert vehicle.position_world[2] >= 0.0
    assert vehicle.position_world[2] == 0.0 and vehicle.velocity_world == (0, 0, 0)
    assert vehicle.landed and vehicle.crashed  # 14 m/s > the 3 m/s crash speed
    assert vehicle.specific_force_body_g == pytest.approx((0, 0, 1))


@pytest.mark.parametrize("name", PROFILES)
def test_hover_equilibrium(name):
    """At the hover command the vehicle holds position (< 1 mm in 2 s) and level."""
    vehicle, u = hovering(name)
    sp = LegacySetpoint(0.0, 0.0, 0.0, u)
    fly(vehicle, sp, 2.0)
    drift = np.subtract(vehicle.position_world, (0.0, 0.0, 5.0))
    assert np.linalg.norm(drift) < 1e-3
    assert max(abs(a) for a in vehicle.euler_world()[:2]) < 1e-9
    assert vehicle.motor_commands == (u, u, u, u)
    assert sum(vehicle.motor_thrusts_n) == pytest.approx(
        load_profile(name).weight_n, rel=1e-4
    )


def test_quaternion_exponential_is_exact_for_a_constant_rate():
    """Spinning about a principal axis with no torque, yaw = rate·t exactly."""
    body = body_of("cf21")
    body.set_state((0, 0, 100.0), (0, 0, 0), (1, 0, 0, 0), (0.0, 0.0, 1.0))
    for _ in range(1000):
        body.step(0, 0, 0, 0)
    angle = 2 * math.atan2(body.qz, body.qw)
    assert angle == pytest.approx(1.0, abs=1e-12)
    assert (body.qx, body.qy) == (0.0, 0.0)


def test_external_force_and_drag():
    """A world force F adds F/m exactly; linear drag gives terminal speed F/c."""
    body = body_of("cf21")
    body.set_state((0, 0, 100.0), (0, 0, 0), (1, 0, 0, 0))
    m = body.mass
    for _ in range(500):
        body.step(0, 0, 0, 0, 0.01, 0.0, m * GRAVITY_M_S2)
    assert body.px == pytest.approx(0.5 * 0.01 / m * 0.5**2, abs=1e-12)
    assert body.pz == pytest.approx(100.0, abs=1e-12)
    body.drag = 0.02
    for _ in range(20000):
        body.step(0, 0, 0, 0, 0.01, 0.0, m * GRAVITY_M_S2)
    assert body.vx == pytest.approx(0.01 / 0.02, rel=1e-6)


@pytest.mark.parametrize("name", PROFILES)
def test_motor_lag_time_constant(name):
    """A thrust step reaches 1 - 1/e (63.2 %) of its size after tau."""
    profile = load_profile(name)
    tau = profile.motor_time_constant_s
    body = body_of(name)
    body.set_state((0, 0, 0), (0, 0, 0), (1, 0, 0, 0))
    steps = round(tau / body.dt)
    for _ in range(steps):
        body.step(0.05, 0.05, 0.05, 0.05)
    assert body.thrusts[0] / 0.05 == pytest.approx(1 - math.exp(-1), abs=1e-12)


def test_ground_contact_lift_off_and_resting_on_the_back():
    """It rests while thrust < weight, lifts off above it, and can lie on its back."""
    body = body_of("cf21", tau=0.0)
    w = body.mass * GRAVITY_M_S2
    for _ in range(100):
        body.step(*[0.99 * w / 4] * 4)
    assert body.on_ground and body.pz == 0.0
    for _ in range(100):
        body.step(*[1.01 * w / 4] * 4)
    assert not body.on_ground and body.pz > 0.0
    body.set_state((0, 0, 0.0), (0, 0, 0), (0.0, 1.0, 0.0, 0.0))  # on its back
    for _ in range(100):
        body.step(*[2 * w / 4] * 4)  # thrust pushes it into the ground
    assert body.on_ground and body.pz == 0.0
    assert body.specific_force_body_g() == pytest.approx((0, 0, -1))


# -- thrust map ----------------------------------------------------------------


def test_cf1_table_map():
    """THESIS Table 3.1 per motor (total / 4), linear to 0 below u = 10001."""
    tm = load_profile("cf1-2014").thrust_map
    f = thrust_function(tm)
    for u, total in [(10001, 0.028), (45000, 0.187), (60000, 0.279)]:
        assert 4 * f(u) == pytest.approx(total, abs=1e-15)
    assert f(0) == 0.0 and f(5000.5) == pytest.approx(0.007 / 2, rel=1e-12)
    assert 4 * f(47500) == pytest.approx((0.187 + 0.218) / 2)
    slope = (0.279 - 0.247) / 5000 / 4
    assert f(65535) == pytest.approx(0.279 / 4 + slope * 5535)
    u = np.linspace(0, 65535, 2001)
    assert np.all(np.diff([f(x) for x in u]) > 0)


def test_cf21_quadratic_map_and_hover_commands():
    """FÖRSTER values of the notes; hover commands balance the weight."""
    f = thrust_function(load_profile("cf21").thrust_map)
    for u, thrust in [(10001, 0.013), (36000, 0.0653), (60000, 0.139), (65535, 0.160)]:
        assert f(u) == pytest.approx(thrust, abs=6e-4)
    assert f(0) == 0.0
    for name, expected in [("cf21", 38200), ("cf1-2014", 44900)]:
        profile = load_profile(name)
        u = hover_command(profile)
        assert u == pytest.approx(expected, abs=50)
        assert 4 * thrust_function(profile.thrust_map)(u) == pytest.approx(
            profile.weight_n, rel=1e-9
        )
        tm = profile.thrust_map
        assert command_for_thrust(tm, thrust_function(tm)(30000.0)) == pytest.approx(
            30000.0, abs=1e-6
        )


def test_yaw_torque_sign():
    """A clockwise propeller pushes the body +z, a counter-clockwise one -z."""
    tm = load_profile("cf21").thrust_map
    assert yaw_torque_n_m(tm, 0.1, +1) == pytest.approx(0.0005964552)
    assert yaw_torque_n_m(tm, 0.1, -1) == pytest.approx(-0.0005964552)


# -- mixer and torque signs -----------------------------------------------------


def test_x_mixer_halving_truncation_and_cap():
    """Halving truncates toward zero; the excess over 65535 comes off all four."""
    assert mix_x_legacy(30000, -3, 0, 0, 0) == (30001, 30001, 29999, 29999)
    assert mix_x_legacy(30000, 0, 0, 5, 0) == (30005, 29995, 30005, 29995)
    m = mix_x_legacy(60000, 20000, 0, 0, 0)  # left motors want 70000
    assert m == (50000 - 4465, 50000 - 4465, 65535, 65535)
    assert mix_x_legacy(1000, 0, 30000, 0, 0) == (16000, 0, 0, 16000)
    assert mix_plus_2014(60000, 0, 10000, 0, 0) == (65535, 60000, 50000, 60000)
    assert mix_plus_2014(1000, 5000, 0, 0, 0) == (1000, 0, 1000, 6000)


def _torque_response(name: str, roll: int, pitch: int, yaw: int) -> tuple:
    """Body rate after 20 ms of mixer output (roll, pitch, yaw) at hover."""
    profile = load_profile(name)
    u = hover_command(profile)
    mix = mix_plus_2014 if profile.mixer.kind == "plus-2014" else mix_x_legacy
    motors = mix(u, roll, pitch, yaw, 0)
    f = thrust_function(profile.thrust_map)
    body = body_of(name, tau=0.0)
    body.set_state((0, 0, 5.0), (0, 0, 0), (1, 0, 0, 0))
    for _ in range(20):
        body.step(*[f(m) for m in motors])
    return motors, (body.wx, body.wy, body.wz)


@pytest.mark.parametrize("name", PROFILES)
def test_mixing_and_torque_signs(name):
    """+roll lifts the left side (right side down), +pitch the nose, +yaw is CW."""
    plus = name == "cf1-2014"
    motors, w = _torque_response(name, 2000, 0, 0)
    left, right = ((3,), (1,)) if plus else ((2, 3), (0, 1))
    assert all(motors[i] > motors[j] for i in left for j in right)
    assert w[0] > 0 and abs(w[1]) < 0.01 * w[0] and abs(w[2]) < 0.01 * w[0]
    motors, w = _torque_response(name, 0, 2000, 0)
    front, back = ((0,), (2,)) if plus else ((0, 3), (1, 2))
    assert all(motors[i] > motors[j] for i in front for j in back)
    assert w[1] < 0 and abs(w[0]) < -0.01 * w[1]  # FLU +y rotation: nose down
    motors, w = _torque_response(name, 0, 0, 2000)
    assert motors[0] > motors[1] and motors[2] > motors[3]  # M1, M3 spin CCW
    assert w[2] < 0 and abs(w[0]) < -0.01 * w[2] and abs(w[1]) < -0.01 * w[2]


@pytest.mark.parametrize("name", PROFILES)
def test_setpoint_signs_move_the_vehicle(name):
    """Packet +roll: right side down, drifts -y; +pitch: nose up, drifts -x."""
    vehicle, u = hovering(name)
    fly(vehicle, LegacySetpoint(5.0, 0.0, 0.0, u), 0.6)
    roll, pitch, _ = vehicle.euler_world()
    assert math.degrees(roll) > 3.0 and abs(pitch) < 1e-3
    assert vehicle.velocity_world[1] < 0.0
    vehicle, u = hovering(name)
    fly(vehicle, LegacySetpoint(0.0, 5.0, 0.0, u), 0.6)
    roll, pitch, _ = vehicle.euler_world()
    assert math.degrees(pitch) < -3.0 and abs(roll) < 1e-3  # FLU pitch < 0: nose up
    assert vehicle.velocity_world[0] < 0.0
    vehicle, u = hovering(name)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 20.0, u), 0.6)
    assert vehicle.omega_body[2] < math.radians(-10.0)  # clockwise from above


def test_start_pose_and_euler_convention():
    """The constructor's yaw is counter-clockwise; euler_world reads it back."""
    vehicle = Vehicle(load_profile("cf21"), (1.0, 2.0, 0.0), yaw_world=0.5)
    assert vehicle.euler_world() == pytest.approx((0.0, 0.0, 0.5))
    assert vehicle.position_world == (1.0, 2.0, 0.0) and vehicle.landed
    q = vehicle.q_world_body
    assert q == pytest.approx((math.cos(0.25), 0, 0, math.sin(0.25)))


@pytest.mark.parametrize("name", PROFILES)
def test_hover_with_motor_lag_variants_is_still_level(name):
    """A profile copy without motor lag hovers as well (tau = 0 is allowed)."""
    profile = dataclasses.replace(load_profile(name), motor_time_constant_s=0.0)
    u = round(hover_command(profile))
    vehicle = Vehicle(profile, (0.0, 0.0, 2.0))
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 1.0)
    assert abs(vehicle.position_world[2] - 2.0) < 1e-3


def test_attitude_noise_reaches_the_controller_only_when_asked():
    """Zero noise: the controller sees the true attitude; noise: it jitters."""
    profile = load_profile("cf21")
    ideal, noisy = Vehicle(profile), Vehicle(profile, seed=3, attitude_noise_rad=0.01)
    assert ideal.attitude_estimate_deg() == pytest.approx((0.0, 0.0, 0.0))
    samples = [noisy.attitude_estimate_deg()[0] for _ in range(2000)]
    assert np.std(samples) == pytest.approx(np.degrees(0.01), rel=0.1)
