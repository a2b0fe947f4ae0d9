"""A mission's ``[vehicle]``: inherited from a vehicle file, checked against one."""

import dataclasses
import math
from pathlib import Path

import pytest

from offboard.mission.file import load_mission, resolve_mission
from offboard.mission.model import MissionError
from offboard.mission.vehicle_check import check_flown_vehicle
from offboard.vehicle.file import VehicleError, load_vehicle

TABLE_4_2 = load_mission("table_4_2")
CF1, CF21 = load_vehicle("cf1-2014"), load_vehicle("cf21")


def with_vehicle(tmp_path: Path, lines: str) -> Path:
    """Table 4.2 with its ``[vehicle]`` table replaced by ``lines``."""
    text = resolve_mission("table_4_2").read_text()
    head, rest = text.split("[vehicle]\n", 1)
    rest = rest.split("[time]", 1)[1]
    path = tmp_path / "m.toml"
    path.write_text(f"{head}[vehicle]\n{lines}\n\n[time]{rest}")
    return path


def test_the_thesis_missions_fit_the_thesis_vehicle():
    check_flown_vehicle(TABLE_4_2.vehicle, CF1)  # nothing raised


def test_another_mass_is_refused_naming_both():
    with pytest.raises(MissionError) as err:
        check_flown_vehicle(TABLE_4_2.vehicle, CF21)
    text = str(err.value)
    assert text.startswith("[vehicle].mass = 0.019: expected the mass of the vehicle")
    assert "cf21" in text and "mass_kg = 0.029 kg" in text
    assert 'profile = "cf21"' in text  # and how to make it fit


def test_a_thrust_range_beyond_the_vehicles_is_refused_inside_it_is_not():
    limits = TABLE_4_2.vehicle
    inside = dataclasses.replace(limits, thrust_min=0.03, thrust_max=0.25)
    check_flown_vehicle(inside, CF1)  # keeping more back is the mission's choice
    cases = (
        ("thrust_max", 0.3, "at most the thrust_max_n"),
        ("thrust_min", 0.02, "at least the thrust_min_n"),
    )
    for key, value, bound in cases:
        with pytest.raises(MissionError) as err:
            check_flown_vehicle(dataclasses.replace(limits, **{key: value}), CF1)
        assert str(err.value).startswith(f"[vehicle].{key} = {value}: expected {bound}")
        assert str(getattr(CF1, f"{key}_n")) in str(err.value)


def test_profile_inherits_mass_and_thrust_limits(tmp_path):
    mission = load_mission(
        with_vehicle(tmp_path, 'profile = "cf21"\ntilt_max_deg = 40.0')
    )
    v = mission.vehicle
    assert (v.mass, v.thrust_min, v.thrust_max) == (0.029, 0.0549, 0.4395)
    assert v.profile == "cf21" and v.tilt_max == pytest.approx(math.radians(40))
    check_flown_vehicle(v, CF21)
    with pytest.raises(MissionError, match="inherited from profile = 'cf21'"):
        check_flown_vehicle(v, CF1)


def test_profile_mistakes_are_named(tmp_path):
    path = with_vehicle(tmp_path, 'profile = "cf3"\ntilt_max_deg = 45.0')
    with pytest.raises(MissionError) as err:
        load_mission(path)
    assert str(err.value).startswith(f"{path}: [vehicle].profile = 'cf3': expected a")
    path = with_vehicle(tmp_path, 'profile = "cf21"\nmass = 0.03\ntilt_max_deg = 45.0')
    with pytest.raises(
        MissionError, match=r"\[vehicle\].mass = 0.03: expected no value"
    ):
        load_mission(path)
    broken = tmp_path / "broken.toml"
    broken.write_text('name = "b"\nmass_kg = 0')
    path = with_vehicle(tmp_path, f'profile = "{broken}"\ntilt_max_deg = 45.0')
    with pytest.raises(VehicleError, match=f"{broken}: mass_kg = 0: expected"):
        load_mission(path)  # the vehicle file's own error names it
