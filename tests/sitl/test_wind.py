"""SITL wind: the model (closed forms), the CLI flags, the force reaching the body."""

import math

import numpy as np
import pytest
from ports import free_udp_port

from protocol.frames import GRAVITY_M_S2
from sitl.cli import build_parser, config_from_args
from sitl.fleet import Fleet
from sitl.fleet_cli import fleet_config_from_args
from sitl.physics.wind import DEFAULT_WIND_DRAG, Gust, WindModel
from sitl.runner import Sitl, SitlConfig


def test_gusts_push_only_inside_their_window():
    w = WindModel(
        gusts=(Gust(1.0, 2.0, (0.01, 0.0, -0.02)), Gust(1.5, 3.0, (0.0, 0.03, 0.0)))
    )
    assert w.force_world(0.99, (5.0, 5.0, 5.0)) == (0.0, 0.0, 0.0)
    assert w.force_world(1.0, (0.0, 0.0, 0.0)) == (0.01, 0.0, -0.02)
    assert w.force_world(1.7, (0.0, 0.0, 0.0)) == (0.01, 0.03, -0.02)  # both
    assert w.force_world(2.0, (0.0, 0.0, 0.0)) == (0.0, 0.03, 0.0)  # t1 excluded
    assert WindModel().calm and not w.calm


def test_steady_wind_is_drag_on_the_air_relative_velocity():
    w = WindModel((1.0, -2.0, 0.0), drag_n_s_per_m=0.02)
    assert w.force_world(0.0, (0.0, 0.0, 0.0)) == pytest.approx((0.02, -0.04, 0.0))
    assert w.force_world(0.0, (1.0, -2.0, 0.0)) == pytest.approx((0.0, 0.0, 0.0))
    assert w.force_world(0.0, (0.0, 0.0, 1.0)) == pytest.approx((0.02, -0.04, -0.02))


@pytest.mark.parametrize(
    "bad",
    [
        lambda: Gust(2.0, 1.0, (0.0, 0.0, 0.0)),
        lambda: Gust(0.0, 1.0, (math.nan, 0.0, 0.0)),
        lambda: WindModel((math.inf, 0.0, 0.0)),
        lambda: WindModel(drag_n_s_per_m=-1.0),
    ],
)
def test_bad_wind_values_are_refused(bad):
    with pytest.raises(ValueError, match="expected"):
        bad()


def test_cli_flags_build_the_model():
    args = build_parser().parse_args(
        ["--wind", "0.5", "0", "0", "--wind-drag", "0.02",
         "--gust", "1", "2", "0.05", "0", "0", "--gust", "3", "4", "0", "0", "0.01"]
    )  # fmt: skip
    wind = config_from_args(args).wind
    assert wind.wind_world == (0.5, 0.0, 0.0) and wind.drag_n_s_per_m == 0.02
    assert wind.gusts == (Gust(1, 2, (0.05, 0, 0)), Gust(3, 4, (0, 0, 0.01)))
    calm = config_from_args(build_parser().parse_args([])).wind
    assert calm.calm and calm.drag_n_s_per_m == DEFAULT_WIND_DRAG


def _falling_sitl(wind: WindModel) -> Sitl:
    """A disarmed vehicle 20 m up (free fall), its telemetry sent nowhere."""
    port = free_udp_port()
    cfg = SitlConfig(profile="cf1-2014", link=f"udpout:127.0.0.1:{port}",
                     start_world=(0.0, 0.0, 20.0), wind=wind)  # fmt: skip
    return Sitl(cfg)


def test_a_gust_accelerates_the_emulated_body_by_f_over_m():
    """Free fall plus a 0.019 N push east on 19 g: x = t^2 / 2 (1 m/s^2)."""
    sitl = _falling_sitl(WindModel(gusts=(Gust(0.0, 10.0, (0.019, 0.0, 0.0)),)))
    try:
        mass = sitl.vehicle.profile.airframe.mass_kg
        assert mass == pytest.approx(0.019)
        sitl.advance(0.5)
        t = sitl.vehicle.t
        x, y, z = sitl.vehicle.position_world
    finally:
        sitl.close()
    assert x == pytest.approx(0.5 * t * t, rel=1e-6)
    assert y == pytest.approx(0.0, abs=1e-12)
    assert z == pytest.approx(20.0 - 0.5 * GRAVITY_M_S2 * t * t, rel=1e-6)


def test_a_steady_wind_drags_the_body_towards_the_wind_speed():
    """Horizontal velocity relaxes to the wind: v = w (1 - exp(-c t / m))."""
    c, w = 0.05, 2.0
    sitl = _falling_sitl(WindModel((w, 0.0, 0.0), drag_n_s_per_m=c))
    try:
        m = sitl.vehicle.profile.airframe.mass_kg
        sitl.advance(1.0)
        t, vx = sitl.vehicle.t, sitl.vehicle.velocity_world[0]
    finally:
        sitl.close()
    expected = w * (1.0 - np.exp(-c * t / m))
    assert vx == pytest.approx(expected, rel=0.02)  # force held over 20 ms passes


def test_a_fleet_flies_in_the_same_wind():
    """``sitl --vehicles 2 --gust ...``: each body pushed by F / its own mass.

    A cf1-2014 (19 g) and a cf21 (29 g) falling from 20 m with 0.019 N east:
    x = F t^2 / (2 m) for each (a fleet once ignored the wind flags).
    """
    ports = [free_udp_port(), free_udp_port()]
    args = build_parser().parse_args(
        ["--vehicles", "2", "--start", *"0 0 20 1 0 20".split(),
         "--links", *[f"udpout:127.0.0.1:{p}" for p in ports],
         "--profiles", "cf1-2014", "cf21", "--gust", "0", "10", "0.019", "0", "0"]
    )  # fmt: skip
    config = fleet_config_from_args(args)
    assert config.wind == WindModel(gusts=(Gust(0.0, 10.0, (0.019, 0.0, 0.0)),))
    fleet = Fleet(config)
    try:
        fleet.advance(0.5)
        t = fleet.t
        for m, x0 in zip(fleet.members, (0.0, 1.0), strict=True):
            mass = m.vehicle.profile.airframe.mass_kg
            x = m.vehicle.position_world[0] - x0
            assert x == pytest.approx(0.019 * t * t / (2.0 * mass), rel=1e-6)
    finally:
        fleet.close()
