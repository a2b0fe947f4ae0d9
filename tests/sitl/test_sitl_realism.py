"""Realism effects against closed forms and published numbers (docs/sitl.md table).

- ``--ideal`` is the vehicle before the effects, tick for tick (golden trace);
- ``thrust``: cf21's battery-compensated linear map (notes §9, §14.1);
- ``battery``: the LiPo's sag and drain, and FW-2014's uncompensated thrust;
- ``drag``, ``rotor-lag``, ``ground-effect``: FÖRSTER, first-order rotor
  speed, Cheeseman-Bennett.
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

import pytest
from sitl_ideal_trace import trace

from sitl.firmware.battery_compensation import CompensatedThrust, UncompensatedThrust
from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.thrust_map import hover_command, thrust_function
from sitl.physics.battery import Battery, open_circuit_v
from sitl.physics.realism import EFFECTS, Realism
from sitl.profile import ProfileError, load_profile
from sitl.vehicle import Vehicle

GOLDEN = Path(__file__).parent / "data" / "ideal_trace.json"


@pytest.mark.parametrize("name", ["cf1-2014", "cf21"])
def test_ideal_is_the_vehicle_before_the_effects(name):
    golden = json.loads(GOLDEN.read_text())[name]
    v = Vehicle(load_profile(name), seed=1, realism=Realism.ideal())
    assert trace(name, v) == golden
    assert trace(name) == golden  # the default is ideal


def test_realism_words():
    assert Realism.parse("ideal") == Realism()
    assert Realism.parse("realistic").names == EFFECTS
    r = Realism.parse("thrust,ground-effect")
    assert r.thrust and r.ground_effect and not r.battery
    assert r.label == "thrust,ground-effect"
    with pytest.raises(ValueError, match="'wings'.*expected ideal, realistic"):
        Realism.parse("thrust,wings")


# -- thrust: battery compensation (cf21) -----------------------------------------


def compensation() -> CompensatedThrust:
    p = load_profile("cf21")
    return CompensatedThrust(p.realism.compensation, p.rates.main_hz)


def test_compensated_pwm_is_the_notes_example():
    """Notes §9: cmd 30000 gives PWM 32053 at 4.2 V and 36385 at 3.7 V."""
    c = compensation()
    c.v_filtered = 4.2
    assert c.pwm(30000) == 32053
    c.v_filtered = 3.7
    assert c.pwm(30000) == 36385


def test_compensated_thrust_is_linear_with_a_dead_zone():
    """F = cmd/65535 x 0.12 N at any voltage the cell can supply; 0 below 0.01282 N."""
    c = compensation()
    for v in (4.2, 3.9, 3.5):
        c.v_filtered = v
        for cmd in (7002, 20000, 38000, 50000, 60000):
            want = cmd / 65535 * 0.12
            # the PWM is truncated: at most 1 count, 5 uN at these voltages
            assert c.thrust_n(cmd, v) == pytest.approx(want, abs=5e-6)
        assert c.thrust_n(7001, v) == 0.0  # 7001/65535 x 0.12 < 0.01282 N
    c.v_filtered = 4.2
    # §14.1: 0.440 N in all (4 x 60000/65535 x 0.12 N, less the PWM truncation)
    assert 4 * c.thrust_n(60000, 4.2) == pytest.approx(
        4 * 60000 / 65535 * 0.12, abs=2e-5
    )


def test_compensation_saturates_below_about_3_08_v():
    """Notes §9: the 0.12 N of a full command needs 3.08 V on the 2.1+ cubic."""
    c = compensation()
    assert c.motor_voltage_for(0.12) == pytest.approx(3.08, abs=0.005)
    c.v_filtered = 3.0
    assert c.pwm(65535) == 65535
    assert c.thrust_n(65535, 3.0) < 0.12 * 0.97


def test_ideal_map_is_steeper_at_hover_and_stronger_at_full():
    """Notes §14.1: Förster at 60000: 0.557 N total (+27 %); slope at hover +45 %."""
    p = load_profile("cf21")
    f = thrust_function(p.thrust_map)
    assert 4 * f(60000) == pytest.approx(0.557, abs=0.001)
    u = hover_command(p)
    slope = (f(u + 1) - f(u - 1)) / 2
    assert slope / (0.12 / 65535) == pytest.approx(1.45, abs=0.02)


def test_compensation_filter_starts_at_4_2_v_with_a_0_1_s_time_constant():
    c = compensation()
    assert c.v_filtered == 4.2
    for _ in range(100):
        c.filter(3.7)
    assert c.v_filtered - 3.7 == pytest.approx(0.5 * 0.99**100, rel=1e-9)


# -- battery -------------------------------------------------------------------------


def test_open_circuit_curve_is_the_firmware_table():
    b = load_profile("cf21").realism.battery
    assert open_circuit_v(b, 0.5) == pytest.approx(3.92)
    assert open_circuit_v(b, 0.95) == pytest.approx(4.15)
    assert open_circuit_v(b, -1.0) == 3.0


@pytest.mark.parametrize("name", ["cf1-2014", "cf21"])
def test_battery_sag_and_drain_at_hover(name):
    """V = OCV(soc) - R I; soc falls by I t / capacity; hover draws capacity / 7 min."""
    p = load_profile(name)
    b = p.realism.battery
    cell = Battery(b, p.weight_n / 4)
    hover = [p.weight_n / 4] * 4
    i = b.base_current_a + b.hover_current_a
    assert cell.load_current_a(hover) == pytest.approx(i)
    assert i == pytest.approx(b.capacity_mah / 1000 / (7 / 60), rel=0.01)
    for _ in range(60_000):
        cell.update(hover, 0.001)
    soc = b.initial_soc - i * 60 / (3.6 * b.capacity_mah)
    assert cell.soc == pytest.approx(soc, rel=1e-9)
    assert cell.voltage_v == pytest.approx(
        open_circuit_v(b, soc) - b.internal_resistance_ohm * i, rel=1e-9
    )
    # twice the thrust draws 2^1.5 times the motor current (momentum theory)
    twice = cell.load_current_a([p.weight_n / 2] * 4) - b.base_current_a
    assert twice == pytest.approx(2**1.5 * b.hover_current_a)


def test_uncompensated_thrust_falls_with_the_voltage_as_the_cubic_does():
    """FW-2014: (V / V_ref)^2 against the 2.1+ cubic of the motor voltage, at hover."""
    p = load_profile("cf1-2014")
    ref = p.realism.battery.map_reference_v
    path = UncompensatedThrust(thrust_function(p.thrust_map), ref)
    u = hover_command(p)
    c = compensation()
    for v in (4.2, 3.9, 3.7):
        ratio = path.thrust_n(u, v) / thrust_function(p.thrust_map)(u)
        d = u / 65535
        cubic = c.thrust_of_voltage(d * v) / c.thrust_of_voltage(d * ref)
        assert ratio == pytest.approx((v / ref) ** 2)
        assert ratio == pytest.approx(cubic, rel=0.015)


def hover_vehicle(name: str, realism: Realism, seconds: float) -> Vehicle:
    p = load_profile(name)
    v = Vehicle(p, (0.0, 0.0, 1.0), realism=realism)
    u = round(hover_command(p))
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    for _ in range(round(seconds * 100)):
        v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        v.step(10)
    return v


def test_cf21_compensated_hover_thrust_does_not_sag_but_cf1_does():
    """At the ideal hover command, cf21 gets 4 x u/65535 x 0.12 N on a sagging cell."""
    r = Realism(thrust=True, battery=True)
    v = hover_vehicle("cf21", r, 2.0)
    u = round(hover_command(load_profile("cf21")))
    assert v.battery_voltage_v < 4.0
    assert sum(v.motor_thrusts_n) == pytest.approx(4 * u / 65535 * 0.12, rel=2e-3)
    p1 = load_profile("cf1-2014")
    w = hover_vehicle("cf1-2014", r, 2.0)
    u1 = round(hover_command(p1))
    ratio = (w.battery_voltage_v / p1.realism.battery.map_reference_v) ** 2
    want = 4 * thrust_function(p1.thrust_map)(u1) * ratio
    assert sum(w.motor_thrusts_n) == pytest.approx(want, rel=2e-3)


# -- rotor effects -------------------------------------------------------------------


def test_rotor_drag_at_hover_is_foersters():
    """Notes §14.5: about 7 mN s/m at hover, 0.25 m/s^2 at 1 m/s on 29 g."""
    p = load_profile("cf21")
    v = Vehicle(p, (0.0, 0.0, 1.0), realism=Realism(drag=True))
    f = p.weight_n / 4
    v.set_state((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), motor_thrusts_n=[f] * 4)
    body = v._body
    kf = p.realism.aero.thrust_coefficient_n_s2
    fx, _, _ = body._rotor_drag_world()
    want = -p.realism.aero.rotor_drag_kg_per_rad[0] * 4 * math.sqrt(f / kf)
    assert fx == pytest.approx(want, rel=1e-12)
    assert -fx / p.airframe.mass_kg == pytest.approx(0.25, abs=0.02)
    # turned 90° in yaw, body y sees the velocity: K_y, same magnitude; z uses K_z
    v.set_state((0.0, 0.0, 1.0), (0.0, 0.0, 1.0), motor_thrusts_n=[f] * 4)
    _, _, fz = body._rotor_drag_world()
    assert fz == pytest.approx(-p.realism.aero.rotor_drag_kg_per_rad[2] * 4
                               * math.sqrt(f / kf), rel=1e-12)  # fmt: skip


def test_rotor_speed_lag_closed_form():
    """w(t) = w1 + (w0 - w1) e^(-t/tau), F = kf w^2 (not a first-order thrust)."""
    p = load_profile("cf21")
    v = Vehicle(p, (0.0, 0.0, 5.0), realism=Realism(rotor_lag=True))
    body = v._body
    kf, tau = p.realism.aero.thrust_coefficient_n_s2, p.motor_time_constant_s
    f0, f1 = 0.02, 0.10
    body.thrusts[:] = [f0] * 4
    body.set_aero(kf, speed_lag=True)
    for _ in range(50):
        body.step(f1, f1, f1, f1)
    w0, w1 = math.sqrt(f0 / kf), math.sqrt(f1 / kf)
    w = w1 + (w0 - w1) * math.exp(-0.05 / tau)
    assert body.thrusts[0] == pytest.approx(kf * w * w, rel=1e-9)
    first_order = f1 + (f0 - f1) * math.exp(-0.05 / tau)
    assert abs(body.thrusts[0] - first_order) > 0.002


@pytest.mark.parametrize("z", [0.0, 0.02, 0.05, 0.2])
def test_ground_effect_is_cheeseman_bennett(z):
    p = load_profile("cf21")
    v = Vehicle(p, (0.0, 0.0, z), realism=Realism(ground_effect=True))
    aero = p.realism.aero
    height = z + aero.rotor_height_m
    gain = 1.0 / (1.0 - (aero.rotor_radius_m / (4 * height)) ** 2)
    assert v._body.ground_effect_gain() == pytest.approx(gain, rel=1e-12)
    if z == 0.0:
        assert gain == pytest.approx(1.09, abs=0.005)


def test_ground_effect_lifts_off_below_the_free_air_hover_command():
    """On the ground, 1/1.09 of the hover thrust in free air already lifts."""
    p = load_profile("cf21")
    u = round(hover_command(p) * 0.97)  # about 94 % of the hover thrust
    for realism, lifts in ((Realism(), False), (Realism(ground_effect=True), True)):
        v = Vehicle(p, (0.0, 0.0, 0.0), realism=realism)
        v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
        for _ in range(100):
            v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
            v.step(10)
        assert (v.position_world[2] > 0.0) is lifts


def test_inlined_thrust_path_is_pwm_then_the_cubic():
    """`thrust_n` (the hot path) = F(PWM/65535 x v_bat) with PWM from `pwm`."""
    rng = random.Random(5)
    c = compensation()
    for _ in range(2000):
        cmd, v_bat = rng.randrange(0, 65536), rng.uniform(3.0, 4.2)
        c.v_filtered = rng.uniform(3.0, 4.2)
        pwm = c.pwm(cmd)
        want = c.thrust_of_voltage(pwm * v_bat / 65535) if pwm else 0.0
        assert c.thrust_n(cmd, v_bat) == pytest.approx(want, abs=1e-15)


@pytest.mark.parametrize(
    "old, new, match",
    [
        ("capacity_mah = 250.0", "capacity_mah = -1.0",
         r"\[realism.battery\].capacity_mah = -1.0: expected a number > 0"),
        ("open_circuit_v = [3.00,", "open_circuit_v = [5.00,",
         r"\[realism.battery\].open_circuit_v .*non-decreasing"),
        ("thrust_min_n = 0.01282", "thrust_min_n = 0.5",
         r"\[realism.thrust_compensation\].thrust_min_n = 0.5"),
        ("float32 = true", "float32 = 1",
         r"\[realism.firmware\].float32 = 1: expected true"),
        ("mocap_latency_s = 0.008", "mocap_latency_s = 3.0",
         r"\[realism.lab\].mocap_latency_s = 3.0"),
    ],
)  # fmt: skip
def test_realism_tables_name_the_bad_value(tmp_path, old, new, match):
    text = (Path(__file__).parents[2] / "sitl" / "profiles" / "cf21.toml").read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(ProfileError, match=match):
        load_profile(bad)
