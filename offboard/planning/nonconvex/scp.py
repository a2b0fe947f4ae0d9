"""Sequential convex programming (SCP) for keep-out obstacles and vehicle pairs.

Keep-out constraints are non-convex. Each SCP iteration linearises them
about the last trajectory into half-spaces (`offboard.planning.nonconvex.keepout`)
and solves the same lossless-convex SOCP as `plan` (the blocks of
`build_program`, one copy per vehicle when several are planned together)
with the half-spaces as extra nonnegative rows ("keepout", "separation")
and a trust region.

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
import os
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from offboard.mission.model import Mission
from offboard.planning import checks
from offboard.planning.backends.clarabel_ import solve_clarabel
from offboard.planning.diagnosis import Diagnosis
from offboard.planning.errors import InfeasibleMission
from offboard.planning.formulation import (
    Layout,
    build_program,
    velocities_from_positions,
)
from offboard.planning.nonconvex.keepout import (
    Halfspaces,
    Trajectory,
    chord_clearances,
    clearance,
    min_separation,
    obstacle_rows,
    pair_chord_distances,
    pair_rows,
    right_of,
)
from offboard.planning.plan import Plan, SolveStats
from offboard.planning.program import BlockSpan, Cone, ConeProgram

_TRACE = os.environ.get("SCP_TRACE")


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
    from offboard.planning.api import PlannerSettings, plan

    guesses = [
        trajectory_of(plan(dataclasses.replace(m, obstacles=()), PlannerSettings()))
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


class _Stack:
    """The SOCPs of M vehicles side by side, ready for extra rows.

    Rows are reordered so all zero-cone rows come first, then the
    nonnegative rows (the extra half-spaces and trust region at their
    end), then the second-order cones, as Clarabel wants.
    """

    def __init__(self, missions: list[Mission]):
        self.missions = missions
        self.programs = [build_program(m) for m in missions]
        self.width = self.programs[0].shape[1]
        self.offsets = [i * self.width for i in range(len(missions))]
        n = self.width * len(missions)
        self.q = np.concatenate([p.q for p in self.programs])
        parts = {"zero": [], "nonneg": [], "soc": []}
        for p in self.programs:
            z, nn = p.n_zero, p.n_zero + p.n_nonneg
            for key, rows in (("zero", slice(0, z)), ("nonneg", slice(z, nn))):
                parts[key].append((p.A[rows], p.b[rows]))
            parts["soc"].append((p.A[nn:], p.b[nn:]))
        self.sections = {
            key: (
                sp.block_diag([a for a, _ in v], format="csr")
                if sum(a.shape[0] for a, _ in v)
                else sp.csr_matrix((0, n)),
                np.concatenate([b for _, b in v]),
            )
            for key, v in parts.items()
        }
        self.soc_dims = tuple(d for p in self.programs for d in p.soc_dims)

    def position_cols(self, vehicle: int, nodes: np.ndarray) -> np.ndarray:
        """Columns (K, 3) of r at ``nodes`` of ``vehicle``."""
        return self.offsets[vehicle] + 3 * nodes[:, None] + np.arange(3)[None, :]

    def _halfspace_rows(self, h: Halfspaces) -> tuple[sp.csr_matrix, np.ndarray]:
        n = self.width * len(self.missions)
        rows, cols, vals = [], [], []
        k = np.arange(h.size)
        for v in range(len(self.missions)):
            mine = h.vehicle == v
            if np.any(mine):
                c = self.position_cols(v, h.node[mine])
                rows.append(np.repeat(k[mine], 3))
                cols.append(c.ravel())
                vals.append(-h.normal[mine].ravel())
            theirs = h.other == v
            if np.any(theirs):
                c = self.position_cols(v, h.node[theirs])
                rows.append(np.repeat(k[theirs], 3))
                cols.append(c.ravel())
                vals.append(h.normal[theirs].ravel())
        if not rows:
            return sp.csr_matrix((0, n)), np.zeros(0)
        a = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(h.size, n),
        )
        return a, -h.offset

    def _trust_rows(self, refs: list[Trajectory], radius: float):
        n = self.width * len(self.missions)
        steps = self.missions[0].steps
        nodes = np.arange(1, steps)
        cols = np.concatenate(
            [self.position_cols(v, nodes).ravel() for v in range(len(refs))]
        )
        ref = np.concatenate([r.position[1:-1].ravel() for r in refs])
        m = len(cols)
        eye = sp.csr_matrix((np.ones(m), (np.arange(m), cols)), shape=(m, n))
        return sp.vstack([eye, -eye]), np.concatenate([ref + radius, radius - ref])

    def program(
        self,
        keepout: Halfspaces,
        separation: Halfspaces,
        refs,
        radius: float,
        slack_weight: float,
    ) -> ConeProgram:
        """The stacked SOCP with these half-spaces (softened) and trust region.

        Every keep-out interval (a group of up to two rows) has its own slack
        ``s >= 0`` (``n . r + s >= offset``), charged ``slack_weight`` per
        metre in the objective, so a subproblem is feasible even when the
        linearisation leaves no room; the slacks come after the vehicles'
        variables. One slack per interval makes the slack sum the linear
        model of the merit's violation (one term per interval).
        """
        (az, bz), (an, bn), (asoc, bsoc) = (
            self.sections[k] for k in ("zero", "nonneg", "soc")
        )
        ak, bk = self._halfspace_rows(keepout)
        asep, bsep = self._halfspace_rows(separation)
        at, bt = self._trust_rows(refs, radius)
        rows = Halfspaces.concat([keepout, separation])
        n_slack = rows.groups
        per_row = sp.csr_matrix(
            (-np.ones(rows.size), (np.arange(rows.size), rows.group)),
            shape=(rows.size, n_slack),
        )

        def pad(x, slack=None):
            right = sp.csr_matrix((x.shape[0], n_slack)) if slack is None else slack
            return sp.hstack([x, right], format="csr")

        blocks = [
            (pad(az), bz),
            (pad(an), bn),
            (pad(ak, per_row[: keepout.size]), bk),
            (pad(asep, per_row[keepout.size :]), bsep),
            (pad(at), bt),
            (
                pad(sp.csr_matrix((n_slack, az.shape[1])), -sp.identity(n_slack)),
                np.zeros(n_slack),
            ),
            (pad(asoc), bsoc),
        ]
        a = sp.vstack([x for x, _ in blocks], format="csc")
        b = np.concatenate([y for _, y in blocks])
        starts = np.cumsum([0] + [x.shape[0] for x, _ in blocks])
        names = ["base_zero", "base_nonneg", "keepout", "separation", "trust_region"]
        names += ["slack"]
        cones = [Cone.ZERO] + [Cone.NONNEG] * 5
        spans = tuple(
            BlockSpan(nm, cn, int(starts[i]), int(starts[i + 1]), np.zeros(0, int), nm)
            for i, (nm, cn) in enumerate(zip(names, cones, strict=True))
        ) + (BlockSpan("base_soc", Cone.SOC, int(starts[6]), int(starts[7]),
                       np.zeros(0, int), "base_soc", 4),)  # fmt: skip
        q = np.concatenate([self.q, np.full(n_slack, slack_weight)])
        return ConeProgram(
            P=None, q=q, A=a, b=b, n_zero=az.shape[0],
            n_nonneg=int(starts[6] - starts[1]), soc_dims=self.soc_dims, spans=spans,
        )  # fmt: skip

    def slack_sum(self, z: np.ndarray) -> float:
        """Sum of the half-space slacks of a stacked solution, m (0 without rows)."""
        return float(np.sum(np.maximum(z[self.width * len(self.missions) :], 0.0)))

    def split(self, z: np.ndarray) -> list[tuple[Trajectory, np.ndarray]]:
        """Each vehicle's (trajectory, sigma) from the stacked solution."""
        out = []
        for m, off in zip(self.missions, self.offsets, strict=True):
            r, u, sigma = Layout(m.steps).split(z[off : off + self.width])
            v = velocities_from_positions(m, r, u)
            out.append((Trajectory(r.copy(), v, u.copy()), sigma.copy()))
        return out


def keepout_halfspaces(
    missions: list[Mission],
    refs: list[Trajectory],
    fixed: list[Trajectory],
    separation: float,
    margins: tuple[float, float],
    reach: float,
) -> tuple[Halfspaces, Halfspaces]:
    """The obstacle and separation half-spaces of one SCP iteration."""
    m0 = missions[0]
    dt, g = m0.dt, m0.gravity
    obstacle_margin, separation_margin = margins
    keep = Halfspaces.concat(
        [
            obstacle_rows(
                i,
                refs[i],
                m.obstacles,
                g,
                dt,
                obstacle_margin,
                reach,
                (m.room_lower, m.room_upper),
            )
            for i, m in enumerate(missions)
        ]
    )
    if not separation:
        return keep, Halfspaces.empty()
    d = separation + separation_margin
    pairs = []
    starts = [m.start_position for m in missions]
    for i in range(len(refs)):
        for j in range(i + 1, len(refs)):
            tie = starts[i] - starts[j]
            pairs.append(
                pair_rows(i, j, refs[i], refs[j], False, d, dt, 2 * reach, tie)
            )
        for f in fixed:
            tie = starts[i] - f.position[0]
            pairs.append(pair_rows(i, -1, refs[i], f, True, d, dt, reach, tie))
    return keep, Halfspaces.concat(pairs)


def _checks(missions, trajs, fixed, separation):
    """(worst clearance, resolution, worst separation or inf) in continuous time."""
    m0 = missions[0]
    worst, resolution = math.inf, 0.0
    for m, t in zip(missions, trajs, strict=True):
        c = clearance(t, m.obstacles, m0.gravity, m0.dt)
        worst, resolution = min(worst, c.clearance_m), max(resolution, c.resolution_m)
    sep = math.inf
    if separation:
        sep = min_separation(list(trajs) + list(fixed), m0.dt)[0]
    return worst, resolution, sep


def violation(
    missions: list[Mission],
    trajs: list[Trajectory],
    fixed: list[Trajectory],
    separation: float,
    margins: tuple[float, float],
    bulge_from: list[Trajectory] | None = None,
) -> float:
    """Keep-out violation of the merit, summed over the intervals, m.

    Per interval and vehicle, ``max(0, obstacle_margin - c)`` with ``c``
    the chord clearance minus the ZOH bulge (`keepout.chord_clearances`);
    per interval and pair (the planned vehicles among themselves and
    against ``fixed``), ``max(0, separation + separation_margin - d)`` with
    ``d`` the relative chord distance minus the bulge. Both are lower
    bounds on the continuous-time distances and exactly what the
    half-spaces linearise, so zero violation passes the continuous-time
    checks, and an iterate satisfies the half-spaces built about itself.
    ``bulge_from`` (default ``trajs``) gives the u of the bulges: with the
    reference, the violation is the one the subproblem's rows model.
    """
    m0 = missions[0]
    bulge = [t.accel for t in (bulge_from or trajs)] + [f.accel for f in fixed]
    total = 0.0
    for m, t, u in zip(missions, trajs, bulge, strict=False):
        c = chord_clearances(t, m.obstacles, m0.gravity, m0.dt, u)
        total += float(np.sum(np.maximum(0.0, margins[0] - c)))
    if not separation:
        return total
    everyone = list(trajs) + list(fixed)
    n = len(trajs)
    pairs = [(i, j) for i in range(n) for j in range(i + 1, len(everyone))]
    dist = pair_chord_distances(everyone, pairs, m0.dt, bulge)
    return total + float(np.sum(np.maximum(0.0, separation + margins[1] - dist)))


def _valid(missions, trajs, fixed, separation) -> bool:
    """The trajectories pass the continuous-time checks (clearance, separation)."""
    worst, _, sep = _checks(missions, trajs, fixed, separation)
    return worst >= 0.0 and (not separation or sep >= separation)


def _infeasible(
    missions: list[Mission], iteration: int, radius: float
) -> InfeasibleMission:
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


def run_scp(
    missions: list[Mission],
    fixed: list[Trajectory] = (),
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
    stack = _Stack(missions)
    margins = (s.obstacle_margin_m, s.separation_margin_m)
    radius = s.trust_radius_m
    gaps, fuels = [], []
    build_s = solve_s = 0.0
    ref: _Iterate | None = None
    best: _Iterate | None = None
    converged, it = False, 0
    while it < s.max_iterations and radius >= s.min_trust_radius_m:
        it += 1
        t0 = time.perf_counter()
        base = refs if ref is None else ref.trajs
        keep, sep = keepout_halfspaces(
            missions, base, fixed, separation, margins, radius * math.sqrt(3)
        )
        program = stack.program(keep, sep, base, radius, s.slack_weight)
        build_s += time.perf_counter() - t0
        sol = solve_clarabel(program)
        solves += 1
        solve_s += sol.solve_s
        if not sol.status.feasible:
            if radius >= s.max_trust_radius_m:
                raise _infeasible(missions, it, radius)
            radius = min(2 * radius, s.max_trust_radius_m)
            continue
        cand = _candidate(stack, sol, missions, fixed, separation, margins, s)
        gaps.append(cand.lossless_gap)
        fuels.append(cand.fuel)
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
    return ScpResult(
        trajectories=tuple(best.trajs),
        sigmas=tuple(best.sigmas),
        fuels=tuple(
            float(m.dt * np.sum(sg))
            for m, sg in zip(missions, best.sigmas, strict=True)
        ),
        iterations=it,
        converged=converged,
        lossless_gaps=tuple(gaps),
        fuel_history=tuple(fuels),
        worst_clearance_m=checked[0],
        clearance_resolution_m=checked[1],
        min_separation_m=checked[2],
        margin_m=margins[0],
        solves=solves,
        solver_iterations=best.solver_iterations,
        build_s=build_s,
        solve_s=solve_s,
    )


def _candidate(stack, sol, missions, fixed, separation, margins, s) -> _Iterate:
    """The iterate of a subproblem solution, with its true violation and merit."""
    parts = stack.split(sol.z)
    trajs = [p for p, _ in parts]
    sigmas = [sg for _, sg in parts]
    fuel = float(sum(m.dt * np.sum(sg) for m, sg in zip(missions, sigmas, strict=True)))
    viol = violation(missions, trajs, fixed, separation, margins)
    return _Iterate(trajs, sigmas, fuel, viol, fuel + s.slack_weight * viol,
                    sol.iterations)  # fmt: skip


def _stuck(missions, it, ref, fixed, separation) -> InfeasibleMission:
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


def plan(mission: Mission, settings=None, scp: ScpSettings = ScpSettings()) -> Plan:
    """Plan a mission with obstacles by SCP (`offboard.planning.plan` calls this).

    Args:
        mission: a mission at a fixed tf; its ``obstacles`` are kept out.
        settings: `PlannerSettings`; only the clarabel backend plans obstacles.
        scp: iteration settings.

    Raises:
        InfeasibleMission: see `run_scp`.
        ValueError: a backend other than clarabel.
    """
    if settings is not None and settings.backend != "clarabel":
        raise ValueError(
            f"backend = {settings.backend!r}: missions with obstacles are planned "
            "with the clarabel backend only"
        )
    t0 = time.perf_counter()
    r = run_scp([mission], s=scp)
    return to_plan(mission, r.trajectories[0], r.sigmas[0], r, t0)
