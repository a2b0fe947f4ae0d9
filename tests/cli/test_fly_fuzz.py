"""``offboard fly`` on random feasible missions: a documented outcome, no traceback.

A few seeds of `fuzz_fly` (tools/fuzz_fly.py) per profile, each mission
flown without and with ``--stretch`` up to the vehicle (no vehicle
answers): the seeds include missions the flight's margins make infeasible
(seeds 4 and 5 on both profiles), which ``--stretch`` then flies.
``python tools/fuzz_fly.py --missions 200`` runs it at scale.
"""

from __future__ import annotations

import fuzz_fly
import pytest

SEEDS = range(3, 5)


@pytest.mark.parametrize("profile", fuzz_fly.PROFILES)
def test_random_feasible_missions_end_in_a_documented_outcome(profile):
    runs: list[fuzz_fly.Fly] = []
    counts = fuzz_fly.fuzz(len(SEEDS), SEEDS[0], (profile,),
                           lambda f, wrong: runs.append(f))  # fmt: skip
    assert counts["problems"] == 0, [f.traceback or f.reason for f in runs]
    assert counts["missions"] == len(SEEDS) and len(runs) == 2 * len(SEEDS)
    plain = [f for f in runs if not f.stretch]
    stretched = [f for f in runs if f.stretch]
    assert {f.preflight for f in plain} == {"planned", "margins_infeasible"}
    assert {f.exit_code for f in plain} == {0, 1}
    assert all(f.preflight == "planned" for f in stretched)  # --stretch flies all
    for a, b in zip(plain, stretched, strict=True):  # (problems: the tf announced)
        if a.preflight == "planned":
            assert b.tf_flown == a.tf_flown  # no need: --stretch changes nothing
