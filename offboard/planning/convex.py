"""Plan a convex mission (no keep-outs): formulate, solve, check, search tf.

The backend (`BACKENDS`) is looked up once per call. "clarabel" solves the
lossless-convex SOCP (the reference); "qoco" the same SOCP with QOCO;
"qpsolvers" solves the minimum-energy QP with a polyhedral inner thrust set
(`polyhedral.py`) through any QP solver qpsolvers has. Feasibility is
always proven with the SOCP: an infeasible mission raises
`InfeasibleMission` with a `Diagnosis`, never a garbage plan.

The SOCP backends take their programs from the cache of structures
(`parametric.PROGRAMS`): the first solve of a mission shape builds it, every
later one (the next tf of a search, a replan from a new state, a diagnosis
probe) only writes new data into it and into the solver kept with it. A
solver that stops without an answer is retried once on rescaled data, then
raises `trouble.NumericalTrouble` naming the mission's conditioning.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission, TimeMode
from offboard.planning import checks, min_time
from offboard.planning.backends import BACKENDS, REFERENCE, Backend
from offboard.planning.diagnosis import Diagnosis, Feasible, diagnose, static_conflicts
from offboard.planning.errors import InfeasibleMission, PlanningError
from offboard.planning.formulation import (
    Layout,
    condensing_elimination,
    velocities_from_positions,
)
from offboard.planning.plan import Plan, SolveStats
from offboard.planning.program import ConeProgram
from offboard.planning.settings import DEFAULT_SETTINGS, PlannerSettings
from offboard.planning.solution import ConeSolution
from offboard.planning.solve.condensing import condensed_solve
from offboard.planning.solve.parametric import PROGRAMS
from offboard.planning.solve.trouble import solve_or_rescale


@dataclass(frozen=True)
class _Solved:
    """One feasible solve at one tf (``build_s``: formulation time, s)."""

    mission: Mission
    solution: ConeSolution
    build_s: float


def _solve(
    m: Mission,
    s: PlannerSettings,
    backend: Backend,
    exclude: frozenset[str] = frozenset(),
    warm_start: np.ndarray | None = None,
) -> _Solved | None:
    """Formulate and solve ``m`` once with ``backend``; None when infeasible.

    ``warm_start`` (a z of the QP's layout) is passed to the QP solver as
    its initial guess; Clarabel and QOCO (interior point) take none.

    Raises:
        NumericalTrouble: an SOCP backend failed, also on rescaled data.
        SolverFailed: the QP backend failed.
    """
    if not backend.reuses:
        t0 = time.perf_counter()
        program = backend.build(m, s, exclude)
        build_s = time.perf_counter() - t0
        solution = backend.solve(program, s, warm_start)
        return _Solved(m, solution, build_s) if solution.status.feasible else None
    t0 = time.perf_counter()
    with PROGRAMS.checkout(m, exclude) as (ws, program):
        build_s = time.perf_counter() - t0

        h = 0.5 * m.dt * m.dt

        def kept(q: ConeProgram, slots: dict) -> ConeSolution:
            """``q`` solved with its structure's kept solvers, condensed if worth it."""
            if not backend.condenses:
                return backend.solve(q, s, warm_start, slots)
            return condensed_solve(
                q, slots, condensing_elimination, h,
                lambda c, c_slots: backend.solve(c, s, warm_start, c_slots),
            )  # fmt: skip

        def solve(p: ConeProgram, reuse: bool) -> ConeSolution:
            if not reuse:
                return backend.solve(p, s, warm_start, None)
            if not s.screen:
                return kept(p, ws.solvers)
            return ws.screen.solve(p, ws.solvers, kept)

        solution = solve_or_rescale(m, program, solve, backend.name)
    return _Solved(m, solution, build_s) if solution.status.feasible else None


def _fuel(found: _Solved) -> float:
    """Dt * sum ||u_k|| of a solve (the SOCP's objective at its optimum), m/s."""
    m = found.mission
    _, u, _ = Layout(m.steps, with_sigma=False).split(found.solution.z)
    return float(m.dt * np.sum(np.linalg.norm(u, axis=1)))


def _socp_feasible(
    s: PlannerSettings,
) -> tuple[Feasible, Callable[[Mission], float | None]]:
    """(is it feasible without these groups, its minimum tf in s) by the SOCP."""
    reference = PlannerSettings(clarabel=s.clarabel, tf_tolerance=s.tf_tolerance)
    socp = BACKENDS[REFERENCE]

    def feasible(m: Mission, exclude: frozenset[str] = frozenset()) -> bool:
        return _solve(m, reference, socp, exclude) is not None

    def tf_min(m: Mission) -> float | None:
        probe = lambda mm: _solve(mm, reference, socp)  # noqa: E731
        found = min_time.min_time(m, probe, s.tf_tolerance)
        return None if found is None else found.tf

    return feasible, tf_min


def diagnose_mission(m: Mission, s: PlannerSettings = DEFAULT_SETTINGS) -> Diagnosis:
    """The diagnosis of a mission that failed to plan with ``s``."""
    feasible, tf_min = _socp_feasible(s)
    if static_conflicts(m):
        return diagnose(m, feasible, tf_min)
    if not BACKENDS[s.backend].socp and feasible(m):
        return Diagnosis(
            ("thrust_facets",),
            f"mission '{m.name}' is feasible as a cone program but not with the "
            f"polyhedral thrust set ({s.azimuth_facets} x {s.elevation_facets} "
            "facets); use more facets or the clarabel backend.",
        )
    if m.time_mode is not TimeMode.FIXED:
        found = tf_min(m)
        if found is None:  # infeasible at every tf: explain it at the reference tf
            d = diagnose(m, feasible, lambda _: None)
            return Diagnosis(d.blocks, d.message, None, d.solves)
        m = m.with_tf(found)
    return diagnose(m, feasible, tf_min)


def _to_plan(
    found: _Solved, s: PlannerSettings, backend: Backend, solves: int, t0: float
) -> Plan:
    """The `Plan` of a feasible solve; ``t0`` is the call's perf_counter start."""
    m, sol = found.mission, found.solution
    r, u, sigma = Layout(m.steps, with_sigma=backend.socp).split(sol.z)
    if not backend.socp:
        sigma = np.linalg.norm(u, axis=1)  # the QP has no slack: sigma = |u|
    v = velocities_from_positions(m, r, u)
    t = np.linspace(0.0, m.tf, m.steps + 1)
    return Plan(
        t=t,
        position=r.copy(),
        velocity=v,
        accel=u.copy(),
        sigma=sigma.copy(),
        fuel=float(m.dt * np.sum(sigma)),
        tf=m.tf,
        status=sol.status.value,
        lossless_gap=checks.lossless_gap(u, sigma),
        intersample=checks.intersample_check(m, t, r, v, u),
        stats=SolveStats(
            backend=backend.label(s),
            solver_status=sol.solver_status,
            build_s=found.build_s,
            solve_s=sol.solve_s,
            iterations=sol.iterations,
            solves=solves,
            total_s=time.perf_counter() - t0,
        ),
        gravity=m.gravity.copy(),
        mission=m.name,
    )


def _diagnosis(m: Mission, s: PlannerSettings, diagnose: bool) -> Diagnosis:
    """`diagnose_mission` when asked to, else an undiagnosed `Diagnosis`."""
    if diagnose:
        return diagnose_mission(m, s)
    return Diagnosis((), f"mission '{m.name}' is infeasible (not diagnosed)")


def plan(
    mission: Mission,
    settings: PlannerSettings = DEFAULT_SETTINGS,
    warm_start: np.ndarray | None = None,
    diagnose: bool = True,
) -> Plan:
    """Plan a mission without keep-outs (`offboard.planning.plan` calls this).

    Minimum fuel at its tf, or after the tf search it asks for; the
    arguments are those of `offboard.planning.plan`.

    Raises:
        InfeasibleMission: no plan exists; ``.diagnosis`` says why.
        SolverFailed: the solver stopped without an answer.
    """
    t0 = time.perf_counter()
    if static_conflicts(mission):  # provable without a solver, at any tf
        raise InfeasibleMission(_diagnosis(mission, settings, diagnose))
    backend = BACKENDS[settings.backend]
    if mission.time_mode is not TimeMode.FIXED and not backend.certifies:
        backend = BACKENDS[REFERENCE]  # the searches need infeasibility proofs
    probe = lambda m: _solve(m, settings, backend)  # noqa: E731
    if mission.time_mode is TimeMode.FIXED:
        found = _solve(mission, settings, backend, warm_start=warm_start)
        solves = 1
    elif mission.time_mode is TimeMode.MIN_TIME:
        result = min_time.min_time(mission, probe, settings.tf_tolerance)
        found, solves = (result.result, result.solves) if result else (None, 0)
    else:
        result = min_time.min_fuel(mission, probe, _fuel, settings.tf_tolerance)
        found, solves = (result.result, result.solves) if result else (None, 0)
    if found is None:
        raise InfeasibleMission(_diagnosis(mission, settings, diagnose))
    if not isinstance(found, _Solved):
        raise PlanningError(f"internal: probe returned {type(found).__name__}")
    return _to_plan(found, settings, backend, solves, t0)
