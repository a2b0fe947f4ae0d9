"""Take-off and landing plans: inside the box of their ends, no overshoot."""

import numpy as np
import pytest

from offboard.flight_plan.build import BOX_MARGIN, DEFAULT_SETTINGS, transfer_plan
from offboard.flight_plan.margins import with_jerk_limit
from offboard.mission.file import load_mission

MISSION = with_jerk_limit(load_mission("table_4_2"), 7.0)
ZERO = np.zeros(3)


def random_ends(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A ground point and a hover point above it anywhere in the thesis room."""
    rng = np.random.default_rng(seed)
    lo, hi = MISSION.room_lower, MISSION.room_upper
    xy = rng.uniform(lo[:2] + 0.2, hi[:2] - 0.2)
    return np.array([*xy, 0.0]), np.array([*xy, rng.uniform(0.5, hi[2] - 0.2)])


@pytest.mark.parametrize("seed", range(4))
def test_a_take_off_climbs_straight_up_to_its_height_and_no_further(seed):
    ground, hover = random_ends(seed)
    p = transfer_plan(MISSION, "takeoff", ground, ZERO, hover, ZERO, DEFAULT_SETTINGS)
    z = p.position[:, 2]
    assert z.max() <= hover[2] + BOX_MARGIN + 1e-6  # fuel-only in the room: +27-38 cm
    assert z.min() >= -BOX_MARGIN - 1e-6
    assert np.abs(p.position[:, :2] - hover[:2]).max() <= BOX_MARGIN + 1e-6
    assert np.allclose(p.position[-1], hover, atol=1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_a_landing_from_rest_descends_without_undershooting_its_flare(seed):
    _, hover = random_ends(seed)
    flare = np.array([*hover[:2], 0.08])
    p = transfer_plan(MISSION, "landing", hover, ZERO, flare, ZERO, DEFAULT_SETTINGS)
    z = p.position[:, 2]
    assert z.min() >= flare[2] - BOX_MARGIN - 1e-6
    assert z.max() <= hover[2] + BOX_MARGIN + 1e-6


def test_a_landing_begun_while_moving_brakes_then_comes_back_without_climbing():
    start, v = np.array([0.0, 0.0, 1.5]), np.array([0.8, 0.3, 0.0])
    flare = np.array([0.0, 0.0, 0.08])
    p = transfer_plan(MISSION, "landing", start, v, flare, ZERO, DEFAULT_SETTINGS)
    assert p.position[:, 2].max() <= start[2] + BOX_MARGIN + 1e-6  # the room: 3 m
    assert p.tf < 10.0
    travel = p.position[:, 0].max()
    assert 0.05 < travel < 1.0  # it had to brake: past the start, not to a wall


@pytest.mark.parametrize("vz", [0.6, -0.6])
def test_a_landing_begun_while_climbing_or_sinking_brakes_within_its_box(vz):
    """Up to where a braking at a quarter g stops, not to the ceiling; in seconds."""
    start, v = np.array([0.0, 0.0, 1.5]), np.array([0.8, 0.3, vz])
    flare = np.array([0.0, 0.0, 0.08])
    p = transfer_plan(MISSION, "landing", start, v, flare, ZERO, DEFAULT_SETTINGS)
    stop_z = start[2] + max(vz, 0.0) ** 2 / (2 * 2.5)
    assert p.position[:, 2].max() <= stop_z + BOX_MARGIN + 1e-6
    assert p.tf < 10.0  # a box ending at the climbing vehicle's height: 40 s
