"""Sequential convex programming (SCP) for keep-out obstacles and vehicle pairs.

Keep-out constraints are non-convex. Each SCP iteration linearises them
about the last trajectory into half-spaces (`offboard.planning.nonconvex.keepout`)
and solves the same lossless-convex SOCP as `plan` (the blocks of
`build_program`, one copy per vehicle when several are planned together)
with the half-spaces as extra nonnegative rows ("keepout", "separation")
and a trust region (`offboard.planning.nonconvex.stack`). This module is
the loop; `offboard.planning.nonconvex.result` makes its plans.

- Initial guess: each vehicle's plan without keep-outs. A guess that
  comes closer than the separation to k others (a symmetric swap makes
  them meet in the middle) is nudged right of its travel (or left, see
  ``side``) by ``amp sin(pi t / tf)``, ``amp = max(nudge, 1.15 (k+1) /
  (2 pi)) * separation``: a roundabout on which the k+1 fit. A chord that
  cuts into an obstacle gets the least-push direction, ties to the right.
- Subproblem: soft half-spaces, one slack per keep-out interval charged
  ``slack_weight`` per metre (an exact penalty), so it stays feasible when
  the linearisation leaves no room; a trust region ``|r_k - r_k,ref| <=
  radius`` per axis at every interior node.
- Merit: ``fuel + slack_weight * violation``, the violation summed per
  interval from the chord distances minus the ZOH bulge (`violation`),
  the true non-convex quantity the half-spaces linearise. The subproblem
  predicts ``merit(ref) - (fuel + slack_weight * sum(slack))``; the
  actual decrease is ``merit(ref) - merit(candidate)`` with the bulges of
  the reference (what the rows model). Ratio < ``accept_ratio``: rejected,
  radius halved; < ``shrink_ratio``: accepted, halved; > ``grow_ratio``:
  accepted, doubled up to ``max_trust_radius_m`` (which also bounds how
  many pairs are within reach and get rows, so the solve time).
- Convergence: the predicted decrease is at most ``fuel_tol_rel`` of the
  merit and the reference passes the continuous-time checks. The result
  is the accepted iterate of least fuel that passes them (so the iteration
  limit still returns a valid plan, with ``converged`` False); without one
  (a local minimum of the violation) `InfeasibleMission` is raised.
- Margins: obstacles are inflated by ``obstacle_margin_m`` and the
  separation by ``separation_margin_m``, plus the ZOH bulge of each
  interval (`keepout`).
- Every iterate's losslessness (max sigma - |u|) is recorded, rejected
  candidates included.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from offboard.mission.model import Mission
from offboard.planning import checks, convex
from offboard.planning.backends import BACKENDS, REFERENCE
from offboard.planning.diagnosis import Diagnosis
from offboard.planning.errors import InfeasibleMission
from offboard.planning.nonconvex.keepout import (
    Trajectory,
    clearance,
    min_separation,
    right_of,
)
from offboard.planning.nonconvex.result import ScpResult, to_plan, trajectory_of
from offboard.planning.nonconvex.stack import (
    StackedProgram,
    keepout_halfspaces,
    violation,
)
from offboard.planning.plan import Plan
from offboard.planning.settings import DEFAULT_SETTINGS, PlannerSettings
from offboard.planning.solution import ConeSolution

_SOCP = BACKENDS[REFERENCE]
"""The backend of every SCP solve (with `DEFAULT_SETTINGS`): the SOCP."""


@dataclass(frozen=True)
class ScpSettings:
    """How the SCP iterates (see the module docstring).

    Attributes:
        max_iterations: SCP iterations at most (convex solves, rejected
            steps included).
        trust_radius_m: first per-axis trust radius about the reference, m.
        min_trust_radius_m: a radius shrunk below this ends the SCP, m.
        max_trust_radius_m: the radius grows at most to this, m.
        fuel_tol_rel: convergence: the subproblem predicts a merit decrease
            of at most this fraction of the merit.
        accept_ratio: a step whose actual merit decrease is less than this
            fraction of the predicted one is rejected (radius halved).
        grow_ratio: an accepted step above this ratio doubles the radius;
            below ``shrink_ratio`` it halves it.
        shrink_ratio: see ``grow_ratio``.
        obstacle_margin_m: obstacle inflation in the constraints, m.
        separation_margin_m: added to the required separation, m.
        nudge: smallest lateral nudge of conflicting initial guesses, in
            units of the separation.
        slack_weight: merit penalty of a metre of keep-out violation (and
            cost of a metre of half-space slack), (m/s)/m; large enough that
            the slacks are zero whenever the linearised subproblem is
            feasible (an exact penalty).
    """

    max_iterations: int = 40
    trust_radius_m: float = 0.25
    min_trust_radius_m: float = 1e-3
    max_trust_radius_m: float = 0.25
    fuel_tol_rel: float = 1e-5
    accept_ratio: float = 0.1
    grow_ratio: float = 0.7
    shrink_ratio: float = 0.25
    obstacle_margin_m: float = 0.01
    separation_margin_m: float = 0.01
    nudge: float = 0.5
    slack_weight: float = 1e3


def initial_guesses(
    missions: list[Mission],
    fixed: list[Trajectory],
    separation: float,
    nudge: float,
    side: float = 1.0,
) -> tuple[list[Trajectory], int]:
    """Plans without keep-outs, nudged apart where they meet (module docstring).

    A guess that comes closer than ``separation`` to ``k`` others is nudged
    ``side`` (+1: right of its travel, -1: left) by ``amp sin(pi t / tf)``
    with ``amp = max(nudge, 1.15 (k + 1) / (2 pi)) separation``: the radius
    of a roundabout on which the ``k + 1`` conflicting vehicles fit
    ``separation`` apart (with 15 % to spare) if they share one meeting
    point, as in a symmetric swap.

    Returns the guesses and the convex solves spent.
    """
    guesses = [
        trajectory_of(
            convex.plan(dataclasses.replace(m, obstacles=()), DEFAULT_SETTINGS)
        )
        for m in missions
    ]
    if not separation:
        return guesses, len(missions)
    everyone = guesses + list(fixed)
    nudged = []
    for i, (m, g) in enumerate(zip(missions, guesses, strict=True)):
        gaps = [
            np.min(np.linalg.norm(g.position - o.position, axis=1))
            for j, o in enumerate(everyone)
            if j != i
        ]
        close = int(np.sum(np.array(gaps) < separation))
        if not close:
            nudged.append(g)
            continue
        amp = max(nudge, 1.15 * (close + 1) / (2 * math.pi)) * separation
        t = np.linspace(0.0, 1.0, m.steps + 1)
        right = right_of(m.final_position - m.start_position)[0]
        bump = side * amp * np.sin(np.pi * t)[:, None] * right
        nudged.append(dataclasses.replace(g, position=g.position + bump))
    return nudged, len(missions)


def _checks(
    missions: list[Mission],
    trajs: Sequence[Trajectory],
    fixed: list[Trajectory],
    separation: float,
) -> tuple[float, float, float]:
    """(worst clearance, its resolution, worst separation or inf), m, continuous."""
    m0 = missions[0]
    worst, resolution = math.inf, 0.0
    for m, t in zip(missions, trajs, strict=True):
        c = clearance(t, m.obstacles, m0.gravity, m0.dt)
        worst, resolution = min(worst, c.clearance_m), max(resolution, c.resolution_m)
    sep = math.inf
    if separation:
        sep = min_separation(list(trajs) + list(fixed), m0.dt)[0]
    return worst, resolution, sep


def _valid(
    missions: list[Mission],
    trajs: list[Trajectory],
    fixed: list[Trajectory],
    separation: float,
) -> bool:
    """The trajectories pass the continuous-time checks (clearance, separation)."""
    worst, _, sep = _checks(missions, trajs, fixed, separation)
    return worst >= 0.0 and (not separation or sep >= separation)


def _infeasible(
    missions: list[Mission], iteration: int, radius: float
) -> InfeasibleMission:
    """The error of a subproblem infeasible at the trust ``radius``, m."""
    names = ", ".join(f"'{m.name}'" for m in missions)
    return InfeasibleMission(
        Diagnosis(
            ("keepout",),
            f"SCP iteration {iteration} for {names}: no trajectory clears the "
            f"obstacles and the other vehicles even with a trust region of "
            f"{radius:g} m; the keep-outs may block every way through (try a "
            "longer tf, a smaller separation or move the obstacles).",
        )
    )


@dataclass
class _Iterate:
    """An SCP iterate: trajectories, sigmas, fuel, violation and merit."""

    trajs: list[Trajectory]
    sigmas: list[np.ndarray]
    fuel: float
    violation_m: float
    merit: float
    solver_iterations: int
    valid: bool = False

    @property
    def lossless_gap(self) -> float:
        """Max (sigma - |u|) over the vehicles, m/s^2 (the relaxation is tight)."""
        return max(
            checks.lossless_gap(t.accel, g)
            for t, g in zip(self.trajs, self.sigmas, strict=True)
        )


def _trust_update(rho: float, radius: float, s: ScpSettings) -> tuple[bool, float]:
    """(accept the step, next radius) from the ratio actual/predicted decrease."""
    if rho < s.accept_ratio:
        return False, radius / 2
    if rho < s.shrink_ratio:
        return True, radius / 2
    if rho > s.grow_ratio:
        return True, min(2 * radius, s.max_trust_radius_m)
    return True, radius


@dataclass
class _Tally:
    """What an SCP spent and saw: solves, times (s), each iterate's gap and fuel."""

    solves: int
    build_s: float = 0.0
    solve_s: float = 0.0
    gaps: list[float] = field(default_factory=list)
    fuels: list[float] = field(default_factory=list)


def _subproblem(
    stack: StackedProgram,
    base: list[Trajectory],
    fixed: list[Trajectory],
    separation: float,
    margins: tuple[float, float],
    radius: float,
    s: ScpSettings,
    tally: _Tally,
) -> ConeSolution:
    """Build and solve the subproblem about ``base`` within ``radius``, m."""
    t0 = time.perf_counter()
    keep, sep = keepout_halfspaces(
        stack.missions, base, fixed, separation, margins, radius * math.sqrt(3)
    )
    program = stack.program(keep, sep, base, radius, s.slack_weight)
    tally.build_s += time.perf_counter() - t0
    sol = _SOCP.solve(program, DEFAULT_SETTINGS, None)
    tally.solves += 1
    tally.solve_s += sol.solve_s
    return sol


def run_scp(
    missions: list[Mission],
    fixed: Sequence[Trajectory] = (),
    separation: float = 0.0,
    s: ScpSettings = ScpSettings(),
    side: float = 1.0,
) -> ScpResult:
    """SCP over the vehicles of ``missions`` (one shared time grid).

    A trust-region penalty SCP (module docstring): each subproblem's
    solution is a candidate, accepted or rejected by the true merit
    ``fuel + slack_weight * violation``; the radius adapts; the result is
    the best accepted iterate that passes the continuous-time checks.

    Args:
        missions: the vehicles planned together (one SOCP per iteration).
        fixed: trajectories of vehicles planned before (kept off, not moved).
        separation: required distance between any two vehicles, m (0: none).
        s: iteration settings.
        side: which side conflicting initial guesses are nudged to (+1
            right of travel, -1 left).

    Raises:
        InfeasibleMission: a mission without keep-outs is infeasible, or an
            SCP subproblem is infeasible at the largest trust region, or no
            accepted iterate passes the checks (the SCP is stuck).
    """
    fixed = list(fixed)
    refs, solves = initial_guesses(missions, fixed, separation, s.nudge, side)
    stack = StackedProgram(missions)
    margins = (s.obstacle_margin_m, s.separation_margin_m)
    radius = s.trust_radius_m
    tally = _Tally(solves)
    ref: _Iterate | None = None
    best: _Iterate | None = None
    converged, it = False, 0
    while it < s.max_iterations and radius >= s.min_trust_radius_m:
        it += 1
        base = refs if ref is None else ref.trajs
        sol = _subproblem(stack, base, fixed, separation, margins, radius, s, tally)
        if not sol.status.feasible:
            if radius >= s.max_trust_radius_m:
                raise _infeasible(missions, it, radius)
            radius = min(2 * radius, s.max_trust_radius_m)
            continue
        cand = _candidate(stack, sol, missions, fixed, separation, margins, s)
        tally.gaps.append(cand.lossless_gap)
        tally.fuels.append(cand.fuel)
        if ref is not None:
            linear = cand.fuel + s.slack_weight * stack.slack_sum(sol.z)
            predicted = ref.merit - linear
            if predicted <= s.fuel_tol_rel * abs(ref.merit):
                converged = ref.valid
                break
            modelled = cand.fuel + s.slack_weight * violation(
                missions, cand.trajs, fixed, separation, margins, ref.trajs
            )
            accept, radius = _trust_update(
                (ref.merit - modelled) / predicted, radius, s
            )
            if not accept:
                continue
        ref = cand
        ref.valid = _valid(missions, ref.trajs, fixed, separation)
        if ref.valid and (best is None or ref.fuel <= best.fuel):
            best = ref
    if best is None:
        raise _stuck(missions, it, ref, fixed, separation)
    checked = _checks(missions, best.trajs, fixed, separation)
    return _result(missions, best, checked, (it, converged), margins, tally)


def _result(
    missions: list[Mission],
    best: _Iterate,
    checked: tuple[float, float, float],
    ended: tuple[int, bool],
    margins: tuple[float, float],
    tally: _Tally,
) -> ScpResult:
    """The `ScpResult` of the best iterate (``ended``: iterations, converged)."""
    return ScpResult(
        trajectories=tuple(best.trajs),
        sigmas=tuple(best.sigmas),
        fuels=tuple(
            float(m.dt * np.sum(sg))
            for m, sg in zip(missions, best.sigmas, strict=True)
        ),
        iterations=ended[0],
        converged=ended[1],
        lossless_gaps=tuple(tally.gaps),
        fuel_history=tuple(tally.fuels),
        worst_clearance_m=checked[0],
        clearance_resolution_m=checked[1],
        min_separation_m=checked[2],
        margin_m=margins[0],
        solves=tally.solves,
        solver_iterations=best.solver_iterations,
        build_s=tally.build_s,
        solve_s=tally.solve_s,
    )


def _candidate(
    stack: StackedProgram,
    sol: ConeSolution,
    missions: list[Mission],
    fixed: list[Trajectory],
    separation: float,
    margins: tuple[float, float],
    s: ScpSettings,
) -> _Iterate:
    """The iterate of a subproblem solution, with its true violation and merit."""
    parts = stack.split(sol.z)
    trajs = [p for p, _ in parts]
    sigmas = [sg for _, sg in parts]
    fuel = float(sum(m.dt * np.sum(sg) for m, sg in zip(missions, sigmas, strict=True)))
    viol = violation(missions, trajs, fixed, separation, margins)
    return _Iterate(trajs, sigmas, fuel, viol, fuel + s.slack_weight * viol,
                    sol.iterations)  # fmt: skip


def _stuck(
    missions: list[Mission],
    it: int,
    ref: _Iterate | None,
    fixed: list[Trajectory],
    separation: float,
) -> InfeasibleMission:
    """The error of an SCP that ends without an iterate passing the checks."""
    names = ", ".join(f"'{m.name}'" for m in missions)
    if ref is None:
        return _infeasible(missions, it, math.nan)
    worst, _, sep = _checks(missions, ref.trajs, fixed, separation)
    return InfeasibleMission(
        Diagnosis(
            ("keepout",),
            f"SCP for {names} stopped after {it} iterations without a valid "
            f"iterate: the best has obstacle clearance {worst:.3f} m and "
            f"separation {sep:.3f} m (required {separation:g} m), a local "
            "minimum of the keep-out violation; the keep-outs may block every "
            "way through (try a longer tf, a smaller separation or move the "
            "obstacles).",
        )
    )


def plan(
    mission: Mission,
    settings: PlannerSettings | None = None,
    scp: ScpSettings = ScpSettings(),
) -> Plan:
    """Plan a mission with obstacles by SCP (`offboard.planning.plan` calls this).

    Args:
        mission: a mission at a fixed tf; its ``obstacles`` are kept out.
        settings: `PlannerSettings`; only the clarabel backend plans obstacles.
        scp: iteration settings.

    Raises:
        InfeasibleMission: see `run_scp`.
        ValueError: a backend other than clarabel.
    """
    if settings is not None and settings.backend != REFERENCE:
        raise ValueError(
            f"backend = {settings.backend!r}: missions with obstacles are planned "
            "with the clarabel backend only"
        )
    t0 = time.perf_counter()
    r = run_scp([mission], s=scp)
    return to_plan(mission, r.trajectories[0], r.sigmas[0], r, t0)
