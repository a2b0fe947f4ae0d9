"""Joint planning of a swarm: one plan per vehicle, all at least d_min apart.

Three methods (``docs/swarms.md``), all sequential convex programming:

- "decomposed" (the default): every vehicle its own SOCP per SCP
  iteration, against its share of the linearised separation from its
  neighbours' previous iterates (the two shares of a pair add up to the
  joint row), solved in parallel (`offboard.planning.nonconvex.decomposed`).
  The swarm's merit decreases at every accepted step, and the subproblems
  stay the size of one vehicle's, so it scales to the 16-49 vehicles of a
  Crazyflie lab (``tools/bench_swarm.py``: M = 16 in about a second, M =
  49 in a few).
- "stacked": one SOCP over all M vehicles per SCP iteration
  (`offboard.planning.nonconvex.scp`), every pair kept apart by a
  half-space per interval. Minimises the fuel sum of the swarm jointly;
  the program grows with M (M times the variables and up to M(M-1)/2 pair
  rows per interval): under a second for M <= 8, a minute and unconverged
  at M = 16.
- "prioritized": vehicle by vehicle in file order, each an SCP of its own
  that keeps off the vehicles already planned (their trajectories are
  fixed). The first vehicles ignore the later ones, so the fuel sum is
  higher and a late vehicle can find no way through (it does at M = 16 on
  the circle swap).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission
from offboard.mission.swarm import Swarm
from offboard.planning.backends import REFERENCE
from offboard.planning.diagnosis import explain_static
from offboard.planning.errors import InfeasibleMission
from offboard.planning.nonconvex.decomposed import DecomposedResult, run_decomposed
from offboard.planning.nonconvex.keepout import Trajectory
from offboard.planning.nonconvex.result import ScpResult, to_plan, trajectory_of
from offboard.planning.nonconvex.scp import ScpSettings, run_scp
from offboard.planning.nonconvex.swarm_merit import separation_check
from offboard.planning.plan import Plan
from offboard.planning.settings import PlannerSettings

METHODS = ("decomposed", "stacked", "prioritized")
"""The swarm planning methods (the module docstring)."""
DEFAULT_METHOD = "decomposed"
"""The method `plan_swarm` uses unless told otherwise: the one that converges
at every swarm size the file format allows."""


@dataclass(frozen=True)
class SwarmPlan:
    """The plans of a swarm on one time grid.

    Attributes:
        swarm: name of the swarm planned.
        vehicle_names: one per plan.
        plans: one ordinary `Plan` per vehicle (same t grid).
        iterations: SCP iterations in total (summed over the vehicles for
            "prioritized"; parallel rounds for "decomposed").
        converged: every SCP converged.
        min_separation_m: worst pairwise distance in continuous time, m.
        worst_clearance_m: worst obstacle clearance in continuous time
            (sampled, `keepout.clearance`), m; inf without obstacles.
        required_separation_m: the swarm's minimum separation, m.
        method: one of `METHODS`.
        solve_time_s: wall time of `plan_swarm`, s.
        executor: where the subproblems ran ("decomposed": "process",
            "thread", "inline" or "dask"; "" otherwise).
        workers: how many ran at once (1 for the other methods).
    """

    swarm: str
    vehicle_names: tuple[str, ...]
    plans: tuple[Plan, ...]
    iterations: int
    converged: bool
    min_separation_m: float
    worst_clearance_m: float
    required_separation_m: float
    method: str
    solve_time_s: float
    executor: str = ""
    workers: int = 1

    @property
    def fuel(self) -> float:
        """Fuel sum of the swarm, m/s."""
        return float(sum(p.fuel for p in self.plans))

    def summary(self) -> dict[str, object]:
        """The scalar facts of the swarm plan, JSON-ready."""
        return {
            "swarm": self.swarm,
            "method": self.method,
            "vehicles": [
                {"name": n} | p.summary()
                for n, p in zip(self.vehicle_names, self.plans, strict=True)
            ],
            "fuel": self.fuel,
            "iterations": self.iterations,
            "converged": self.converged,
            "min_separation_m": self.min_separation_m,
            "required_separation_m": self.required_separation_m,
            "worst_clearance_m": (
                self.worst_clearance_m
                if math.isfinite(self.worst_clearance_m)
                else None
            ),
            "solve_time_ms": 1e3 * self.solve_time_s,
        } | ({"executor": self.executor, "workers": self.workers}
             if self.executor else {})  # fmt: skip


def _plan_one(
    m: Mission, done: list[Trajectory], d: float, scp: ScpSettings
) -> ScpResult:
    """SCP of one vehicle against the planned ones, its guess nudged right, then left.

    A later vehicle's SCP can stall at a local minimum of the violation
    (the planned ones block the side its guess went to); the other side is
    the second start. The error of the last start is raised if both stall.
    """
    error = None
    for side in (1.0, -1.0):
        try:
            return run_scp([m], fixed=done, separation=d, s=scp, side=side)
        except InfeasibleMission as exc:
            error = exc
    raise error


def _scp_result(r: DecomposedResult, vehicle: int, dt: float) -> ScpResult:
    """One vehicle's `ScpResult` view of a decomposed result (for its `Plan`)."""
    return ScpResult(
        trajectories=(r.trajectories[vehicle],),
        sigmas=(r.sigmas[vehicle],),
        fuels=(float(dt * np.sum(r.sigmas[vehicle])),),
        iterations=r.iterations,
        converged=r.converged,
        lossless_gaps=tuple(r.lossless_gaps),
        fuel_history=tuple(r.fuel_history),
        worst_clearance_m=r.worst_clearance_m,
        clearance_resolution_m=r.clearance_resolution_m,
        min_separation_m=r.min_separation_m,
        margin_m=0.0,
        solves=r.solves,
        solver_iterations=r.solver_iterations,
        build_s=r.build_s,
        solve_s=r.solve_s,
    )


def plan_swarm(
    swarm: Swarm,
    settings: PlannerSettings | None = None,
    method: str = DEFAULT_METHOD,
    scp: ScpSettings | None = None,
    executor: str = "auto",
) -> SwarmPlan:
    """Plan every vehicle of ``swarm`` (see the module docstring).

    Args:
        swarm: the vehicles, shared room, obstacles and separation.
        settings: `PlannerSettings`; only the clarabel backend is supported.
        method: one of `METHODS` (default `DEFAULT_METHOD`).
        scp: SCP iteration settings (None: the defaults).
        executor: "decomposed" only: where the subproblems run
            (`offboard.planning.nonconvex.executors`: "auto", "process",
            "thread", "inline" or a Dask scheduler address).

    Raises:
        InfeasibleMission: a vehicle's mission is infeasible on its own, or
            the SCP finds no separated plan (the message says which).
        ValueError: an unknown method or executor, or a backend other than
            clarabel.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: expected one of {', '.join(METHODS)}")
    if settings is not None and settings.backend != REFERENCE:
        raise ValueError(
            f"backend = {settings.backend!r}: swarms are planned with clarabel only"
        )
    scp = scp or ScpSettings()
    t0 = time.perf_counter()
    missions = list(swarm.missions)
    for m in missions:  # what needs no solver (cannot hover, ...), per vehicle
        if (found := explain_static(m)) is not None:
            raise InfeasibleMission(found)
    d = swarm.min_separation_m
    ran = ("", 1)
    if method == "decomposed":
        r = run_decomposed(tuple(missions), d, scp, executor)
        plans = tuple(
            to_plan(m, t, sg, _scp_result(r, i, m.dt), t0)
            for i, (m, t, sg) in enumerate(
                zip(missions, r.trajectories, r.sigmas, strict=True)
            )
        )
        iterations, converged, ran = r.iterations, r.converged, (r.executor, r.workers)
    elif method == "stacked":
        r = run_scp(missions, separation=d, s=scp)
        plans = tuple(
            to_plan(m, t, sg, r, t0)
            for m, t, sg in zip(missions, r.trajectories, r.sigmas, strict=True)
        )
        iterations, converged = r.iterations, r.converged
    else:
        done: list[Trajectory] = []
        plan_list, iterations, converged = [], 0, True
        for m in missions:
            r = _plan_one(m, done, d, scp)
            plan_list.append(to_plan(m, r.trajectories[0], r.sigmas[0], r, t0))
            done.append(r.trajectories[0])
            iterations += r.iterations
            converged = converged and r.converged
        plans = tuple(plan_list)
    trajs = [trajectory_of(p) for p in plans]
    separation = separation_check(trajs, missions[0].dt, d).distance_m
    return SwarmPlan(
        swarm=swarm.name,
        vehicle_names=swarm.vehicle_names,
        plans=plans,
        iterations=iterations,
        converged=converged,
        min_separation_m=separation,
        worst_clearance_m=min(p.stats.worst_clearance_m for p in plans),
        required_separation_m=d,
        method=method,
        solve_time_s=time.perf_counter() - t0,
        executor=ran[0],
        workers=ran[1],
    )
