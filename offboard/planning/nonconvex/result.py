"""What an SCP returns: the trajectories (`ScpResult`) and each vehicle's `Plan`.

`to_plan` turns one vehicle of an `ScpResult` into the ordinary `Plan`
every other part of `offboard` flies, with the SCP's facts in its stats
(`ScpStats`); `trajectory_of` goes the other way.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission
from offboard.planning import checks
from offboard.planning.nonconvex.keepout import Trajectory
from offboard.planning.plan import Plan, SolveStats


@dataclass(frozen=True)
class ScpStats(SolveStats):
    """`SolveStats` of an SCP plan, with the SCP's own facts.

    ``iterations`` is the solver iterations of the last convex solve,
    ``solves`` all convex solves (initial guesses included), ``build_s``
    and ``solve_s`` are summed over the SCP iterations.

    Attributes:
        scp_iterations: SCP iterations (convex subproblems solved).
        converged: the convergence test passed (else the iteration limit).
        worst_clearance_m: smallest obstacle clearance in continuous time
            (sampled, `keepout.clearance`), m; inf without obstacles.
        clearance_resolution_m: the sampled clearance is exact to this, m.
        min_separation_m: smallest distance to another vehicle in
            continuous time, m; inf when planned alone.
        lossless_gaps: max (sigma - |u|) of every iterate, m/s^2.
        fuel_history: fuel of every iterate, m/s.
        margin_m: obstacle margin in force at the end, m.
    """

    scp_iterations: int = 0
    converged: bool = False
    worst_clearance_m: float = math.inf
    clearance_resolution_m: float = 0.0
    min_separation_m: float = math.inf
    lossless_gaps: tuple[float, ...] = ()
    fuel_history: tuple[float, ...] = ()
    margin_m: float = 0.0


@dataclass(frozen=True)
class ScpResult:
    """Trajectories of the planned vehicles and how the SCP went."""

    trajectories: tuple[Trajectory, ...]
    sigmas: tuple[np.ndarray, ...]
    fuels: tuple[float, ...]
    iterations: int
    converged: bool
    lossless_gaps: tuple[float, ...]
    fuel_history: tuple[float, ...]
    worst_clearance_m: float
    clearance_resolution_m: float
    min_separation_m: float
    margin_m: float
    solves: int
    solver_iterations: int
    build_s: float
    solve_s: float


def trajectory_of(p: Plan) -> Trajectory:
    """The `Trajectory` of a plan."""
    return Trajectory(p.position, p.velocity, p.accel)


def to_plan(
    m: Mission, traj: Trajectory, sigma: np.ndarray, r: ScpResult, t0: float
) -> Plan:
    """The ordinary `Plan` of one vehicle of an SCP result."""
    t = np.linspace(0.0, m.tf, m.steps + 1)
    return Plan(
        t=t,
        position=traj.position.copy(),
        velocity=traj.velocity.copy(),
        accel=traj.accel.copy(),
        sigma=sigma.copy(),
        fuel=float(m.dt * np.sum(sigma)),
        tf=m.tf,
        status="optimal",
        lossless_gap=checks.lossless_gap(traj.accel, sigma),
        intersample=checks.intersample_check(
            m, t, traj.position, traj.velocity, traj.accel
        ),
        stats=ScpStats(
            backend="clarabel",
            solver_status="Solved",
            build_s=r.build_s,
            solve_s=r.solve_s,
            iterations=r.solver_iterations,
            solves=r.solves,
            total_s=time.perf_counter() - t0,
            scp_iterations=r.iterations,
            converged=r.converged,
            worst_clearance_m=r.worst_clearance_m,
            clearance_resolution_m=r.clearance_resolution_m,
            min_separation_m=r.min_separation_m,
            lossless_gaps=r.lossless_gaps,
            fuel_history=r.fuel_history,
            margin_m=r.margin_m,
        ),
        gravity=m.gravity.copy(),
        mission=m.name,
    )
