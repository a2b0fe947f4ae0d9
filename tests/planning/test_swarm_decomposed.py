"""The decomposed swarm SCP on seeded generated swarms: converged, separated, lossless.

Every check is independent of the planner's own: the separation by dense
sampling of the plans' continuous ZOH paths, the obstacle clearance by
sampling, the limits from the plan's u and sigma, the fuel against the
swarm's free plans (a lower bound) and the stacked method (a peer).
"""

import itertools
import json
import math
import multiprocessing
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from offboard.cli.main import main
from offboard.mission.model import Mission, VehicleLimits
from offboard.mission.obstacles import Cylinder
from offboard.mission.swarm import Swarm
from offboard.planning import plan
from offboard.planning.nonconvex.decomposed import run_decomposed
from offboard.planning.nonconvex.keepout import Trajectory, min_separation
from offboard.planning.nonconvex.shares import pair_shares
from offboard.planning.nonconvex.swarm import DEFAULT_METHOD, plan_swarm
from offboard.planning.nonconvex.swarm_guess import crossing_guesses
from offboard.planning.nonconvex.swarm_merit import own_bulges, separation_check
from offboard.vehicle.file import load_vehicle

TOL = 1e-6
PROFILES = ("cf1-2014", "cf21")


def generated_swarm(
    seed: int, size: int, profile: str, obstacle: bool, separation: float = 0.4
) -> Swarm:
    """``size`` vehicles of ``profile`` with random starts; odd seeds swap them.

    Starts (and finals) are 1.5 separations apart at least; an odd seed
    gives each vehicle another's start as its final (crossing swaps), an
    even one fresh random finals. ``obstacle`` puts a pillar in the middle.
    """
    rng = np.random.default_rng(seed)
    v = load_vehicle(profile)
    limits = VehicleLimits(v.mass_kg, v.thrust_min_n, v.thrust_max_n, math.radians(40))
    lo, hi = np.array([-2.0, -2.0, 0.5]), np.array([2.0, 2.0, 1.8])

    def points() -> np.ndarray:
        pts: list[np.ndarray] = []
        while len(pts) < size:
            p = np.append(
                rng.uniform(lo[:2] + 0.3, hi[:2] - 0.3), rng.uniform(0.8, 1.4)
            )
            far = all(np.linalg.norm(p - q) >= 1.5 * separation for q in pts)
            if far and not (obstacle and np.linalg.norm(p[:2]) < 0.7):
                pts.append(p)
        return np.array(pts)

    starts = points()
    finals = starts[rng.permutation(size)] if seed % 2 else points()
    pillar = (Cylinder(np.zeros(2), 0.3, 0.0, 3.0),) if obstacle else ()
    tf = float(rng.uniform(6.0, 9.0))
    missions = tuple(
        Mission(
            vehicle=limits, tf=tf, steps=24, room_lower=lo, room_upper=hi,
            start_position=s, start_velocity=np.zeros(3), final_position=f,
            final_velocity=np.zeros(3), obstacles=pillar, name=f"gen{seed}/v{i}",
        )
        for i, (s, f) in enumerate(zip(starts, finals, strict=True))
    )  # fmt: skip
    names = tuple(f"v{i}" for i in range(size))
    return Swarm(f"gen{seed}", missions, names, separation)


def circle_swap(size: int, radius: float = 1.6) -> Swarm:
    """``size`` vehicles on a circle, each to the antipodal point (all meet)."""
    gen = generated_swarm(1, 2, "cf1-2014", False)
    m0 = gen.missions[0]
    missions = []
    for i in range(size):
        a = 2 * math.pi * i / size
        start = np.array([radius * math.cos(a), radius * math.sin(a), 1.0])
        missions.append(
            Mission(
                vehicle=m0.vehicle, tf=7.0, steps=24, room_lower=m0.room_lower,
                room_upper=m0.room_upper, start_position=start,
                start_velocity=np.zeros(3),
                final_position=np.array([-start[0], -start[1], 1.0]),
                final_velocity=np.zeros(3), name=f"circle/v{i}",
            )
        )  # fmt: skip
    return Swarm("circle", tuple(missions), tuple(f"v{i}" for i in range(size)), 0.4)


def dense_separation(plans, per_interval: int = 100) -> float:
    """Smallest pairwise distance of the plans' continuous paths, sampled densely."""
    t = np.linspace(0.0, plans[0].tf, plans[0].steps * per_interval + 1)
    pos = [p.sample(t)[0] for p in plans]
    return min(
        float(np.min(np.linalg.norm(a - b, axis=1)))
        for a, b in itertools.combinations(pos, 2)
    )


def assert_within_limits(m: Mission, p) -> None:
    """Lossless, thrust bounds, tilt and room at the nodes, ends met (independent)."""
    norm = np.linalg.norm(p.accel, axis=1)
    assert np.max(np.abs(p.sigma - norm)) <= TOL  # lossless
    assert np.all(norm >= m.vehicle.rho1 - TOL) and np.all(norm <= m.vehicle.rho2 + TOL)
    cos_tilt = math.cos(m.vehicle.tilt_max)
    assert np.all(p.accel[:, 2] >= norm * cos_tilt - TOL)
    assert np.all(p.position >= m.room_lower - TOL)
    assert np.all(p.position <= m.room_upper + TOL)
    np.testing.assert_allclose(p.position[0], m.start_position, atol=TOL)
    np.testing.assert_allclose(p.position[-1], m.final_position, atol=TOL)
    np.testing.assert_allclose(p.velocity[-1], m.final_velocity, atol=1e-5)


CASES = [(seed, profile, obstacle) for seed in (1, 2, 5)
         for profile in PROFILES for obstacle in (False, True)]  # fmt: skip


@pytest.mark.parametrize(("seed", "profile", "obstacle"), CASES)
def test_generated_swarms_converge_separated_and_lossless(seed, profile, obstacle):
    swarm = generated_swarm(seed, 5, profile, obstacle)
    sp = plan_swarm(swarm, method="decomposed", executor="inline")
    assert sp.method == "decomposed" and sp.converged
    d = swarm.min_separation_m
    dense = dense_separation(sp.plans)
    assert dense >= d
    assert sp.min_separation_m >= d and sp.min_separation_m <= dense + 1e-9
    for m, p in zip(swarm.missions, sp.plans, strict=True):
        assert_within_limits(m, p)
        assert max(p.stats.lossless_gaps) <= TOL
        if obstacle:
            t = np.linspace(0.0, p.tf, p.steps * 100 + 1)
            assert np.min(m.obstacles[0].signed_distance(p.sample(t)[0])) >= 0.0
    free = sum(plan(m).fuel for m in swarm.missions)
    # the separation costs little; each solve's fuel is exact to ~1e-8 relative
    assert free * (1 - 1e-6) <= sp.fuel <= free * 1.01


@pytest.mark.parametrize("seed", [1, 5])
def test_fuel_matches_the_stacked_peer(seed):
    swarm = generated_swarm(seed, 4, "cf1-2014", False)
    decomposed = plan_swarm(swarm, method="decomposed", executor="inline")
    stacked = plan_swarm(swarm, method="stacked")
    # both are local optima of a non-convex problem from different guesses:
    # within 0.01 % of each other, not a theorem to the last digit
    assert abs(decomposed.fuel / stacked.fuel - 1) <= 1e-4


def test_a_crossing_swap_converges_with_the_merit_decreasing():
    swarm = circle_swap(10)
    r = run_decomposed(swarm.missions, swarm.min_separation_m, executor="inline")
    assert r.converged and r.min_separation_m >= swarm.min_separation_m
    merits = np.array(r.merit_history)
    assert len(merits) >= 3  # several accepted steps to compare
    assert np.all(np.diff(merits) < 0)  # every accepted step lowers the merit
    exact = min_separation(list(r.trajectories), swarm.missions[0].dt)[0]
    assert r.min_separation_m == pytest.approx(exact, abs=1e-12)


def test_threads_give_the_inline_plan():
    swarm = generated_swarm(3, 4, "cf21", True)
    inline = plan_swarm(swarm, executor="inline")
    threads = plan_swarm(swarm, executor="thread")
    assert threads.executor == "thread" and inline.executor == "inline"
    assert threads.iterations == inline.iterations
    for a, b in zip(inline.plans, threads.plans, strict=True):
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)


def test_unknown_executor_is_refused():
    with pytest.raises(ValueError, match="executor = 'gpu'"):
        plan_swarm(circle_swap(2), executor="gpu")


def _random_trajectory(rng, steps: int, dt: float) -> Trajectory:
    u = rng.normal(0, 3, (steps, 3)) + [0, 0, 9.81]
    r = np.zeros((steps + 1, 3))
    v = np.zeros((steps + 1, 3))
    r[0], v[0] = rng.normal(0, 0.6, 3), rng.normal(0, 0.5, 3)
    a = u + [0, 0, -9.81]
    for k in range(steps):
        r[k + 1] = r[k] + dt * v[k] + dt * dt / 2 * a[k]
        v[k + 1] = v[k] + dt * a[k]
    return Trajectory(r, v, u)


def test_separation_check_is_the_exact_minimum_of_every_pair():
    rng = np.random.default_rng(7)
    dt = 0.2
    trajs = [_random_trajectory(rng, 12, dt) for _ in range(6)]
    check = separation_check(trajs, dt, 0.3)
    exact, pair, when = min_separation(trajs, dt)
    assert check.distance_m == pytest.approx(exact, abs=1e-12)
    assert check.pair == pair and check.time_s == pytest.approx(when, abs=1e-9)
    assert check.exact_intervals < 15 * 12  # the bounds pruned most intervals


def test_pair_shares_add_up_to_the_joint_row():
    """Shares satisfied by both => the pair's chord keeps d + both bulges."""
    rng = np.random.default_rng(11)
    m = circle_swap(2).missions[0]
    ri = _random_trajectory(rng, m.steps, m.dt)
    rj = _random_trajectory(rng, m.steps, m.dt)
    d = 0.5
    a, b = pair_shares(m, (0, 1), (ri, rj), d, 10.0, np.array([1.0, 0, 0]))
    assert a.size and a.size == b.size
    np.testing.assert_array_equal(a.node, b.node)
    np.testing.assert_allclose(a.normal, -b.normal)
    bi = own_bulges(m, ri)[a.interval]
    bj = own_bulges(m, rj)[a.interval]
    # r_i, r_j meeting both shares (own bulges b_i, b_j): n.(r_i - r_j) >= d + b_i + b_j
    np.testing.assert_allclose(a.offset + b.offset, d, atol=1e-12)
    # at the reference, each is short by half of the joint gap
    n = a.normal
    gap = d + bi + bj - np.sum(n * (ri.position[a.node] - rj.position[a.node]), axis=1)
    short_i = a.offset + bi - np.sum(n * ri.position[a.node], axis=1)
    short_j = b.offset + bj + np.sum(n * rj.position[a.node], axis=1)
    np.testing.assert_allclose(short_i, gap / 2, atol=1e-12)
    np.testing.assert_allclose(short_j, gap / 2, atol=1e-12)


def test_crossing_guess_spreads_a_swap_round_the_centre():
    swarm = circle_swap(8)
    free = [
        Trajectory(p.position, p.velocity, p.accel)
        for p in (plan(m) for m in swarm.missions)
    ]
    guess = crossing_guesses(swarm.missions, free, swarm.min_separation_m)
    mid = swarm.missions[0].steps // 2
    pos = np.stack([g.position[mid] for g in guess])
    gaps = [np.linalg.norm(a - b) for a, b in itertools.combinations(pos, 2)]
    assert min(gaps) >= swarm.min_separation_m  # no longer all at the centre
    # one rotation sense: every vehicle keeps the centre on its left (it is
    # right of the centre as it passes), counter-clockwise seen from above
    for m, g in zip(swarm.missions, guess, strict=True):
        travel = m.final_position - m.start_position
        assert np.cross(travel, g.position[mid])[2] < 0


def test_default_method_is_decomposed_and_the_cli_plans_with_it(capsys):
    assert DEFAULT_METHOD == "decomposed"
    assert main(["plan", "swap4", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "decomposed" and out["converged"]
    assert out["min_separation_m"] >= out["required_separation_m"]
    assert all(v["lossless_gap"] <= TOL for v in out["vehicles"])


@pytest.mark.flight
def test_a_process_pool_gives_the_inline_plan_and_stops_its_workers():
    swarm = circle_swap(8)
    inline = plan_swarm(swarm, executor="inline")
    pooled = plan_swarm(swarm, executor="process")
    assert pooled.executor == "process" and pooled.workers >= 1
    assert pooled.converged and pooled.iterations == inline.iterations
    for a, b in zip(inline.plans, pooled.plans, strict=True):
        np.testing.assert_allclose(a.position, b.position, atol=1e-9)
    assert dense_separation(pooled.plans) >= swarm.min_separation_m
    # the pool is shut down with the plan: no worker outlives it
    assert not multiprocessing.active_children()


_DASK_CHILD = """
import json, sys
import distributed  # the [cluster] extra, which the [test] extra takes in
import numpy as np
sys.path.insert(0, sys.argv[2])
from test_swarm_decomposed import generated_swarm
from offboard.planning.nonconvex.swarm import plan_swarm
with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                              dashboard_address=None) as cluster:
    remote = plan_swarm(generated_swarm(5, 5, "cf21", True),
                        executor=cluster.scheduler_address)
np.save(sys.argv[1], np.stack([p.position for p in remote.plans]))
print(json.dumps({"executor": remote.executor, "workers": remote.workers,
                  "converged": remote.converged, "iterations": remote.iterations}))
"""


@pytest.mark.flight
def test_a_dask_cluster_by_address_gives_the_inline_plan(tmp_path):
    """A real scheduler and two workers, reached by address, in a child process.

    Not in this one: distributed keeps a thread for good once used, and a
    process with more than one thread gives the later tests' process pools
    forkserver instead of fork (`offboard.planning.nonconvex.executors`).
    """
    swarm = generated_swarm(5, 5, "cf21", True)
    inline = plan_swarm(swarm, executor="inline")
    out = tmp_path / "positions.npy"
    child = subprocess.run(
        [sys.executable, "-c", _DASK_CHILD, str(out), str(Path(__file__).parent)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert child.returncode == 0, child.stderr[-3000:]
    remote = json.loads(child.stdout.strip().splitlines()[-1])
    assert remote["executor"] == "dask" and remote["workers"] == 2
    assert remote["converged"] and remote["iterations"] == inline.iterations
    positions = np.load(out)
    assert len(positions) == len(inline.plans)
    for a, b in zip(inline.plans, positions, strict=True):
        np.testing.assert_allclose(a.position, b, atol=1e-9)
