"""tools/thesis_like.py: seeded thesis-like missions, feasible as written."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
import thesis_like

from offboard.mission.file import load_mission
from offboard.planning import plan
from offboard.vehicle.file import load_vehicle

PROFILES = ("cf1-2014", "cf21")
SEEDS = range(8)


@pytest.mark.parametrize("profile", PROFILES)
def test_missions_are_thesis_like_and_feasible(tmp_path, profile):
    """The room, at rest at both ends, 1-2 waypoints, tf in [3.5, 6] s, the profile."""
    counts = set()
    for seed in SEEDS:
        path = thesis_like.thesis_like_mission(seed, profile, tmp_path)
        assert path == tmp_path / f"thesis_like_{seed}_{profile}.toml"
        doc = tomllib.loads(path.read_text())
        assert doc["vehicle"] == {"profile": profile, "tilt_max_deg": 45.0}
        m = load_mission(path)
        v = load_vehicle(profile)
        assert (m.vehicle.mass, m.vehicle.thrust_min, m.vehicle.thrust_max) == (
            v.mass_kg, v.thrust_min_n, v.thrust_max_n)  # fmt: skip
        assert 3.5 <= m.tf <= 6.0
        assert m.room_lower.tolist() == [-2.5, -2.5, 0.0]
        assert m.room_upper.tolist() == [2.5, 2.5, 3.0]
        assert not m.start_velocity.any() and not m.final_velocity.any()
        assert len(m.waypoints) in (1, 2)
        counts.add(len(m.waypoints))
        ends = [m.start_position, m.final_position]
        for p in ends + [w.position for w in m.waypoints]:
            assert np.all(p >= m.room_lower) and np.all(p <= m.room_upper)
        assert all(0 < w.time < m.tf for w in m.waypoints)
        assert plan(m).status == "optimal"  # as `offboard plan` solves it
    assert counts == {1, 2}


def test_same_seed_same_file_and_seeds_differ(tmp_path):
    """The stream is the seed's: the same text again; another seed, another mission."""
    a = thesis_like.thesis_like_mission(3, "cf21", tmp_path).read_text()
    (tmp_path / "again").mkdir()
    b = thesis_like.thesis_like_mission(3, "cf21", tmp_path / "again").read_text()
    c = thesis_like.thesis_like_mission(4, "cf21", tmp_path).read_text()
    assert a == b and a != c
