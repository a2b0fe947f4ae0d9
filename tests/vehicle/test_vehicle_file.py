"""Vehicle files: the shipped ones, any airframe's, and every mistake named."""

import math
from pathlib import Path

import numpy as np
import pytest
from vehicle_helpers import hovering

from offboard.guidance.thrust_map import load_thrust_map, thrust_map_names
from offboard.guidance.vehicle_thrust import thrust_model
from offboard.vehicle.file import VehicleError, load_vehicle, vehicle_names
from offboard.vehicle.model import FittedMap
from offboard.vehicle.thrust_model import LinearThrust
from sitl.firmware.commander import LegacySetpoint
from sitl.physics.realism import Realism
from sitl.profile import load_profile, profile_names

GOOD = """
name = "quad250"
description = "a 250 mm quadrotor on PX4"
mass_kg = 0.8
thrust_min_n = 1.0
thrust_max_n = 16.0
attitude_lag_s = 0.12

[thrust]
model = "linear"
hover_fraction = 0.45
"""


def write(tmp_path: Path, text: str, name: str = "v.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_profile_is_a_vehicle():
    """``--profile X`` means ``--vehicle X``: each thrust map has its vehicle.

    ``X-ideal`` is the emulator's ``sitl --ideal`` vehicle of profile ``X``.
    """
    assert set(thrust_map_names()) <= set(vehicle_names())
    assert set(profile_names()) <= set(vehicle_names())
    for name in vehicle_names():
        v = load_vehicle(name)
        assert v.name == name
        assert isinstance(v.thrust, FittedMap) and v.thrust.path.stem == name
        m = load_thrust_map(v.thrust.path)  # the map covers the thrust range
        assert m.force_min_n == pytest.approx(v.thrust_min_n, rel=0.01)
        assert m.force_max_n == pytest.approx(v.thrust_max_n, rel=0.01)
        profile = load_profile(name.removesuffix("-ideal"))  # its own mass
        assert v.mass_kg == profile.airframe.mass_kg


def t63_roll_step_s(name: str) -> float:
    """Time to 63 % of a 10 deg roll step at hover in the emulator, s.

    With the firmware's own semantics (the emulator's default; ``-ideal``
    vehicles without them).
    """
    profile = name.removesuffix("-ideal")
    firmware = Realism(firmware=not name.endswith("-ideal"))
    vehicle, u = hovering(profile, realism=firmware)
    step = LegacySetpoint(10.0, 0.0, 0.0, u)
    for k in range(600):
        if k % 10 == 0:
            vehicle.set_setpoint(step)
        vehicle.step()
        if math.degrees(vehicle.euler_world()[0]) >= 10.0 * (1 - math.exp(-1)):
            return (k + 1) * 1e-3
    raise AssertionError("the step did not reach 63 % in 0.6 s")


@pytest.mark.parametrize("name", ["cf1-2014", "cf21", "cf21-ideal"])
def test_the_shipped_attitude_lag_is_the_emulators_63_percent_time(name):
    """cf1-2014 0.271 s (the 2014 angle loop's time step; 0.259 s without)."""
    assert load_vehicle(name).attitude_lag_s == pytest.approx(
        t63_roll_step_s(name), rel=0.02
    )


@pytest.mark.parametrize("name", ["cf1-2014", "cf21"])
def test_drag_lean_and_motor_lag_are_the_emulated_vehicles(name):
    """Each number of the vehicle file against the profile the emulator flies.

    Drag: Förster's ``K (4 w_hover) / m`` with ``w_hover`` from ``kf w^2 =
    m g / 4``; lean: the Mahony filter's ``twoKp / 2``; thrust lag: the
    motors' time constant.
    """
    v, p = load_vehicle(name), load_profile(name)
    aero = p.realism.aero
    w_hover = math.sqrt(v.weight_n / 4 / aero.thrust_coefficient_n_s2)
    drag = np.array(aero.rotor_drag_kg_per_rad) * 4 * w_hover / v.mass_kg
    assert v.drag_per_s == pytest.approx(tuple(drag), abs=1e-3)
    assert v.tilt_correction_per_s == pytest.approx(p.realism.estimator.two_kp / 2)
    assert v.thrust_lag_s == p.motor_time_constant_s
    assert (v.rotor_radius_m, v.rotor_height_m) == (
        aero.rotor_radius_m,
        aero.rotor_height_m,
    )
    ideal = load_vehicle(f"{name}-ideal") if name == "cf21" else None
    if ideal is not None:  # the ideal emulator: no drag, an exact attitude
        assert ideal.drag_per_s == (0, 0, 0) and ideal.tilt_correction_per_s == 0
        assert ideal.rotor_radius_m == 0


def test_any_airframe_with_a_linear_thrust_model(tmp_path):
    v = load_vehicle(write(tmp_path, GOOD))
    assert (v.name, v.mass_kg, v.thrust_min_n, v.thrust_max_n) == (
        "quad250",
        0.8,
        1.0,
        16.0,
    )
    assert v.thrust == LinearThrust(0.45, 0.8) and v.attitude_lag_s == 0.12
    assert v.source.endswith("v.toml")
    model = thrust_model(v)
    assert model.normalized_from_force(0.8 * 9.81) == pytest.approx(0.45)


def test_a_map_beside_the_file(tmp_path):
    shipped = load_thrust_map("cf21")
    (tmp_path / "mine.toml").write_text(shipped_path().read_text())
    linear = 'model = "linear"\nhover_fraction = 0.45'
    text = GOOD.replace(linear, 'model = "map"\nmap = "mine.toml"')
    v = load_vehicle(write(tmp_path, text))
    assert v.thrust == FittedMap(tmp_path / "mine.toml")
    forces = np.linspace(1.0, 15.0, 5)
    assert [thrust_model(v).normalized_from_force(f) for f in forces] == [
        shipped.normalized_from_force(f) for f in forces
    ]


def shipped_path() -> Path:
    thrust = load_vehicle("cf21").thrust
    assert isinstance(thrust, FittedMap)
    return thrust.path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("mass_kg = 0.8", "mass_kg = -1", "mass_kg = -1: expected a number > 0 kg"),
        ("mass_kg = 0.8\n", "", "mass_kg = None: expected a value"),
        ("thrust_max_n = 16.0", "thrust_max_n = 7.0",
         "thrust_max_n = 7.0: expected > thrust_min_n = 1.0 N and > the weight m g = "
         "7.848 N"),
        ("attitude_lag_s = 0.12", "attitude_lag = 0.12",
         "attitude_lag = 0.12: expected a known key of the top level"),
        ("hover_fraction = 0.45", "hover_fraction = 1.0",
         "[thrust].hover_fraction = 1.0: expected a normalized thrust 0 < hover < 1"),
        ('model = "linear"', 'model = "quadratic"',
         "[thrust].model = 'quadratic': expected one of 'map', 'linear'"),
        ('model = "linear"\nhover_fraction = 0.45', 'model = "map"\nmap = "nope"',
         "[thrust].map = 'nope': expected a thrust map file (beside the vehicle "
         "file) or a shipped map: cf1-2014, cf21"),
        ('model = "linear"\nhover_fraction = 0.45', 'model = "map"\nhover_fraction = 1',
         "[thrust].hover_fraction = 1: expected a known key of [thrust]: map, model"),
        ("[thrust]", "[thrust_model]", "thrust_model = "),
        ("name = ", "name = 3 #", "name = 3: expected a non-empty string"),
        ("mass_kg = 0.8", "mass_kg = 0.8\nbattery_reference_v = -3.7",
         "battery_reference_v = -3.7: expected a number in [0.0, 60.0] V"),
    ],
)  # fmt: skip
def test_mistakes_name_the_file_the_key_the_value_and_the_expectation(
    tmp_path, old, new, message
):
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(VehicleError) as err:
        load_vehicle(path)
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value)


def test_unknown_vehicles_and_broken_files():
    with pytest.raises(VehicleError, match="vehicle = 'cf3': expected a vehicle file"):
        load_vehicle("cf3")
    with pytest.raises(VehicleError, match="expected valid TOML"):
        load_vehicle(Path(__file__))  # a file, but no TOML


def test_the_battery_reference_is_the_emulated_vehicles():
    """The reference voltage is the one the emulator's thrust scales from.

    cf1-2014 does not compensate its cell; cf21's firmware does: none.
    """
    assert load_vehicle("cf1-2014").battery_reference_v == (
        load_profile("cf1-2014").realism.battery.map_reference_v
    )
    assert load_profile("cf21").realism.compensation is not None
    assert load_vehicle("cf21").battery_reference_v == 0.0


def excess_delay_s(name: str, w: float = 5.0, amplitude_deg: float = 3.0) -> float:
    """The attitude loop's delay beyond its file's first-order lag, s.

    A roll sine of ``w`` rad/s at hover in the emulator (the firmware's own
    semantics; ``-ideal`` without): the response's phase, fitted over two
    periods after 2 s, less ``-atan(w attitude_lag_s)``, over ``w``.
    """
    lag = load_vehicle(name).attitude_lag_s
    firmware = Realism(firmware=not name.endswith("-ideal"))
    vehicle, u = hovering(name.removesuffix("-ideal"), realism=firmware)
    ts, rolls = [], []
    for k in range(int((2.0 + 4 * math.pi / w) * 1000)):
        if k % 10 == 0:
            roll = amplitude_deg * math.sin(w * k * 1e-3)
            vehicle.set_setpoint(LegacySetpoint(roll, 0.0, 0.0, u))
        vehicle.step()
        if k >= 2000:
            ts.append((k + 1) * 1e-3)
            rolls.append(vehicle.euler_world()[0])
    t = np.array(ts)
    basis = np.stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)], axis=1)
    a, b, _ = np.linalg.lstsq(basis, np.array(rolls), rcond=None)[0]
    return (-math.atan(w * lag) - math.atan2(b, a)) / w


@pytest.mark.parametrize("name", ["cf1-2014", "cf21", "cf21-ideal"])
def test_the_shipped_attitude_delay_is_the_emulators_phase_beyond_the_lag(name):
    """cf1-2014 26 ms, cf21 23 ms at 5 rad/s: what the feed-forward leads by."""
    assert load_vehicle(name).attitude_delay_s == pytest.approx(
        excess_delay_s(name), rel=0.1
    )
