"""The decomposed swarm SCP: every vehicle its own SOCP, solved in parallel.

One iteration (``docs/swarms.md``, "decomposed"):

1. About the reference (the last accepted iterate), every vehicle gets its
   obstacle half-spaces and its share of the separation half-spaces of
   each neighbour within reach (`shares`: the two shares of a pair add up
   to the joint linearised row, so vehicles moving at once keep it).
2. Each vehicle's SOCP (its dynamics, thrust cone, tilt, room, waypoints:
   `vehicle_program`) with those rows softened (one slack per interval,
   charged ``slack_weight`` per metre) and its own trust radius is solved,
   all vehicles in parallel (`executors`).
3. The candidate (every vehicle's solution) is judged by the swarm's
   merit ``fuel + slack_weight * violation`` (`swarm_merit`). Predicted
   decrease: merit(reference) minus the sum of the subproblems' objectives
   (>= 0, the reference is feasible in each). Actual decrease: merit(ref)
   minus merit(candidate). Ratio >= ``accept_ratio``: every vehicle moves;
   else only the vehicles whose own ratio (their local merit, half of each
   pair term) passes move, if that still decreases the merit by
   ``accept_ratio`` of their predicted decrease; else nobody moves. Every
   accepted step lowers the merit: the merit of the references decreases
   monotonically. Each vehicle's radius is halved when its ratio is below
   ``shrink_ratio`` (or it was not moved), doubled (to at most
   ``max_trust_radius_m``) above ``grow_ratio``.
4. Converged: the predicted decrease is at most ``fuel_tol_rel`` of the
   merit and the reference passes the continuous-time checks (exact
   pairwise minimum distance, `swarm_merit.separation_check`; sampled
   obstacle clearance). The result is the valid reference of least fuel.

The first iteration solves every vehicle without keep-outs or trust region
(its free plan); the guess about which the second one linearises is those
free plans kept right round their conflicts (`swarm_guess`), accepted as
the reference whatever its merit.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.diagnosis import Diagnosis
from offboard.planning.errors import InfeasibleMission
from offboard.planning.formulation import velocities_from_positions
from offboard.planning.nonconvex.executors import SubproblemPool
from offboard.planning.nonconvex.keepout import Trajectory, clearance
from offboard.planning.nonconvex.scp import ScpSettings
from offboard.planning.nonconvex.shares import shared_rows
from offboard.planning.nonconvex.swarm_guess import crossing_guesses
from offboard.planning.nonconvex.swarm_merit import (
    LocalMerit,
    local_merit,
    model_at_reference,
    separation_check,
)
from offboard.planning.nonconvex.vehicle_program import Outcome, Rows, Task

INFEASIBLE_GROWTH = 4.0
"""A vehicle's subproblem infeasible at its radius is retried at up to this
many times ``max_trust_radius_m`` before the SCP gives up."""


@dataclass
class _Iterate:
    """Every vehicle's trajectory and sigma, with the merit split per vehicle."""

    trajs: list[Trajectory]
    sigmas: list[np.ndarray]
    merit: LocalMerit
    valid: bool = False
    separation_m: float = math.inf
    clearance_m: float = math.inf
    clearance_resolution_m: float = 0.0


@dataclass
class DecomposedResult:
    """What `run_decomposed` returns (the best valid iterate and the history).

    Attributes:
        trajectories, sigmas: per vehicle.
        iterations: SCP iterations (parallel rounds of subproblems).
        converged: the convergence test passed.
        min_separation_m: exact continuous-time minimum pairwise distance, m.
        worst_clearance_m, clearance_resolution_m: obstacle clearance, m.
        lossless_gaps: max (sigma - |u|) of every candidate, m/s^2.
        fuel_history, merit_history: of every accepted reference, m/s.
        pairs_with_rows: per iteration, the pairs within reach.
        solves, solve_s, build_s: subproblems solved and their time, s.
        solver_iterations: interior-point iterations of the last round.
        workers, executor: how they were solved.
    """

    trajectories: tuple[Trajectory, ...]
    sigmas: tuple[np.ndarray, ...]
    iterations: int
    converged: bool
    min_separation_m: float
    worst_clearance_m: float
    clearance_resolution_m: float
    lossless_gaps: list[float] = field(default_factory=list)
    fuel_history: list[float] = field(default_factory=list)
    merit_history: list[float] = field(default_factory=list)
    pairs_with_rows: list[int] = field(default_factory=list)
    solves: int = 0
    solve_s: float = 0.0
    build_s: float = 0.0
    solver_iterations: int = 0
    workers: int = 1
    executor: str = "inline"


def _trajectory(m: Mission, o: Outcome) -> Trajectory:
    return Trajectory(o.position, velocities_from_positions(m, o.position, o.accel),
                      o.accel)  # fmt: skip


def _lossless(o: Outcome) -> float:
    return float(np.max(o.sigma - np.linalg.norm(o.accel, axis=1)))


class _Run:
    """One decomposed SCP (state shared by its steps)."""

    def __init__(
        self,
        missions: tuple[Mission, ...],
        separation: float,
        s: ScpSettings,
        pool: SubproblemPool,
    ) -> None:
        self.missions, self.separation = missions, separation
        self.s, self.pool = s, pool
        self.margins = (s.obstacle_margin_m, s.separation_margin_m)
        self.result = DecomposedResult((), (), 0, False, math.inf, math.inf, 0.0)
        self.result.workers, self.result.executor = pool.workers, pool.kind

    def solve(self, tasks: list[Task]) -> list[Outcome]:
        """Solve ``tasks``; the infeasible ones again with a larger radius."""
        t0 = time.perf_counter()
        out = self.pool.solve(tasks)
        while True:
            bad = [(t, o) for t, o in zip(tasks, out, strict=True) if not o.feasible]
            if not bad:
                break
            limit = INFEASIBLE_GROWTH * self.s.max_trust_radius_m
            if any(t.radius_m >= limit for t, _ in bad):
                raise _infeasible(self.missions, [t.vehicle for t, _ in bad],
                                  self.result.iterations)  # fmt: skip
            retry = [Task(t.vehicle, t.reference, t.rows, min(2 * t.radius_m, limit),
                          t.slack_weight) for t, _ in bad]  # fmt: skip
            again = {o.vehicle: o for o in self.pool.solve(retry)}
            out = [again.get(o.vehicle, o) for o in out]
            self.result.solves += len(retry)
        self.result.solves += len(tasks)
        self.result.solve_s += time.perf_counter() - t0
        self.result.solver_iterations = max(o.iterations for o in out)
        self.result.lossless_gaps.append(max(_lossless(o) for o in out))
        return out

    def iterate_of(self, trajs: list[Trajectory], sigmas: list[np.ndarray]):
        merit = local_merit(self.missions, trajs, sigmas, self.separation,
                            self.margins, self.s.slack_weight)  # fmt: skip
        return _Iterate(trajs, sigmas, merit)

    def check(self, it: _Iterate) -> None:
        """Set ``it``'s continuous-time checks and validity."""
        m0 = self.missions[0]
        sep = separation_check(it.trajs, m0.dt, self.separation).distance_m
        worst, resolution = math.inf, 0.0
        for m, t in zip(self.missions, it.trajs, strict=True):
            if m.obstacles:
                c = clearance(t, m.obstacles, m0.gravity, m0.dt)
                worst = min(worst, c.clearance_m)
                resolution = max(resolution, c.resolution_m)
        it.separation_m, it.clearance_m = sep, worst
        it.clearance_resolution_m = resolution
        it.valid = worst >= 0.0 and (not self.separation or sep >= self.separation)

    def tasks(self, ref: _Iterate, radii: np.ndarray) -> list[Task]:
        t0 = time.perf_counter()
        rows, pairs = shared_rows(self.missions, ref.trajs, radii, self.separation,
                                  self.margins)  # fmt: skip
        self.result.pairs_with_rows.append(pairs)
        self.result.build_s += time.perf_counter() - t0
        return [Task(i, t.position, r, float(rad), self.s.slack_weight)
                for i, (t, r, rad) in enumerate(zip(ref.trajs, rows, radii,
                                                   strict=True))]  # fmt: skip

    def free_plans(self) -> _Iterate:
        """Round 0: every vehicle alone (no keep-outs, no trust region)."""
        tasks = [Task(i, np.zeros((m.steps + 1, 3)), Rows.empty(), math.inf, 0.0)
                 for i, m in enumerate(self.missions)]  # fmt: skip
        out = self.solve(tasks)
        trajs = [_trajectory(m, o) for m, o in zip(self.missions, out, strict=True)]
        guess = crossing_guesses(self.missions, trajs, self.separation)
        return self.iterate_of(guess, [o.sigma for o in out])


def _infeasible(missions, vehicles: list[int], it: int) -> InfeasibleMission:
    names = ", ".join(f"'{missions[v].name}'" for v in vehicles)
    return InfeasibleMission(
        Diagnosis(
            ("keepout",),
            f"decomposed SCP iteration {it}: the subproblem of {names} is "
            "infeasible even with a wide trust region; its own mission cannot "
            "follow the reference (try a longer tf or fewer waypoints).",
        )
    )


def _stuck(run: _Run, ref: _Iterate) -> InfeasibleMission:
    names = ", ".join(f"'{m.name}'" for m in run.missions)
    return InfeasibleMission(
        Diagnosis(
            ("keepout",),
            f"decomposed SCP for {names} stopped after {run.result.iterations} "
            f"iterations without a valid iterate: the last has separation "
            f"{ref.separation_m:.3f} m (required {run.separation:g} m) and "
            f"obstacle clearance {ref.clearance_m:.3f} m, a local minimum of the "
            "keep-out violation (try a longer tf, a smaller separation or a "
            "larger room).",
        )
    )


def _ratio(actual, predicted):
    """Ratio actual / predicted, elementwise; 1 where nothing was predicted."""
    predicted = np.asarray(predicted, float)
    safe = np.where(predicted > 0, predicted, 1.0)
    return np.where(predicted > 0, np.asarray(actual) / safe, 1.0)


def run_decomposed(
    missions: tuple[Mission, ...],
    separation: float,
    s: ScpSettings | None = None,
    executor: str = "auto",
) -> DecomposedResult:
    """The decomposed SCP of ``missions`` (module docstring).

    ``s``: iteration settings (None: the defaults); ``executor``: see
    `offboard.planning.nonconvex.executors`.

    Raises:
        InfeasibleMission: a vehicle's subproblem is infeasible even without
            the trust region's limit, or no iterate passes the checks.
        ValueError: an unknown executor.
    """
    with SubproblemPool(missions, executor) as pool:
        run = _Run(missions, separation, s or ScpSettings(), pool)
        return _loop(run)


def _loop(run: _Run) -> DecomposedResult:
    s, res = run.s, run.result
    ref = run.free_plans()
    radii = np.full(len(run.missions), s.trust_radius_m)
    best: _Iterate | None = None
    first = True
    while res.iterations < s.max_iterations and np.max(radii) >= s.min_trust_radius_m:
        res.iterations += 1
        tasks = run.tasks(ref, radii)
        out = run.solve(tasks)
        cand = run.iterate_of(
            [_trajectory(m, o) for m, o in zip(run.missions, out, strict=True)],
            [o.sigma for o in out],
        )
        at_ref = np.array([
            model_at_reference(m, t, sg, task.rows, s.slack_weight)
            for m, t, sg, task in zip(run.missions, ref.trajs, ref.sigmas, tasks,
                                      strict=True)
        ])  # fmt: skip
        pred_i = np.maximum(at_ref - np.array([o.objective for o in out]), 0.0)
        predicted = float(np.sum(pred_i))
        if not first and predicted <= s.fuel_tol_rel * abs(ref.merit.total):
            res.converged = ref.valid
            break
        if first:
            moved = np.ones(len(out), bool)
        else:
            moved = _accepted(run, ref, cand, pred_i, radii)
        if not np.any(moved):
            continue
        if not np.all(moved):
            cand = run.iterate_of(
                [c if k else r for c, r, k in zip(cand.trajs, ref.trajs, moved,
                                                  strict=True)],
                [c if k else r for c, r, k in zip(cand.sigmas, ref.sigmas, moved,
                                                  strict=True)],
            )  # fmt: skip
        first = False
        ref = cand
        run.check(ref)
        res.fuel_history.append(float(np.sum(ref.merit.fuel)))
        res.merit_history.append(ref.merit.total)
        if ref.valid and (best is None or np.sum(ref.merit.fuel)
                          <= np.sum(best.merit.fuel)):  # fmt: skip
            best = ref
    if best is None:
        if first:
            run.check(ref)
        raise _stuck(run, ref)
    res.trajectories, res.sigmas = tuple(best.trajs), tuple(best.sigmas)
    res.min_separation_m = best.separation_m
    res.worst_clearance_m = best.clearance_m
    res.clearance_resolution_m = best.clearance_resolution_m
    return res


def _accepted(
    run: _Run, ref: _Iterate, cand: _Iterate, pred_i: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """Which vehicles move (module docstring, step 3); ``radii`` updated in place."""
    s = run.s
    actual_i = ref.merit.local - cand.merit.local
    rho_i = _ratio(actual_i, pred_i)
    predicted = float(np.sum(pred_i))
    rho = float(np.sum(actual_i)) / predicted if predicted > 0 else 1.0
    if rho >= s.accept_ratio:
        moved = np.ones(len(radii), bool)
    else:
        moved = rho_i >= s.accept_ratio
        if np.any(moved) and not np.all(moved):
            trial = [c if k else r for c, r, k in zip(cand.trajs, ref.trajs, moved,
                                                      strict=True)]  # fmt: skip
            sig = [c if k else r for c, r, k in zip(cand.sigmas, ref.sigmas, moved,
                                                    strict=True)]  # fmt: skip
            mixed = run.iterate_of(trial, sig)
            gain = ref.merit.total - mixed.merit.total
            if gain < s.accept_ratio * float(np.sum(pred_i[moved])):
                moved[:] = False
        else:
            moved[:] = False
    shrink = (~moved) | (rho_i < s.shrink_ratio)
    grow = moved & (rho_i > s.grow_ratio)
    radii[shrink] /= 2
    radii[grow] = np.minimum(2 * radii[grow], s.max_trust_radius_m)
    return moved
