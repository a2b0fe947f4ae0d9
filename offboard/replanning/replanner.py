"""Receding-horizon replanning: solve the remaining mission, keep the last good plan.

Each `Replanner.replan` builds the remaining mission from the splice state
at the switch time (`remaining_mission`, `splice_start`) and solves it as
the same lossless-convex problem (`offboard.planning.plan`). A result is
accepted only when it is feasible, finished within its deadline (one
replan period by default, measured on the clock passed in: the vehicle
clock in flight) and lossless (``lossless_gap`` within tolerance);
otherwise it is rejected, counted by reason, and the last good plan stays.
After ``max_failures`` rejections in a row `Replanner.failed` is set (the
runner then holds and ends with ``Outcome.REPLAN_FAILED``).

Arrival (`Arrival`): FIXED keeps the arrival time; MIN re-minimises the
remaining time a little at every replan -- it tries the remaining time
shortened by ``min_time_step`` (relative), then unchanged, then lengthened,
and takes the first feasible one, so the arrival follows the minimum time
over successive replans at no more than three solves each (a full tf
search is ten or more solves, too slow for a 50 ms period).

Grid: a replan switches in at a *node* of the current plan
(`Replanner.switch_time`) and keeps its step, so with a fixed arrival the
new grid is exactly the tail of the old one. A fuel-optimal plan is
bang-bang (thrust at its floor or ceiling, switching at nodes); a grid
shifted by a fraction of a step would move those switches and step the
feed-forward by up to the whole thrust range (10 m/s^2 on Table 4.2) at
a switch. On the same grid the switches stay put, and from the planned
state the new plan *is* the old tail (principle of optimality). MIN
arrival rescales the step by ``min_time_step`` and gives this up.

Solves: every replan goes through `offboard.planning.plan`, so a remaining
mission of a shape already seen (the same remaining steps, waypoints and
corridors: two replans switching at the same node, the tries of MIN arrival
or of a target) reuses the planner's kept structure and Clarabel solver and
only updates its data (`offboard.planning.solve.parametric`). Interior-point
solvers take no warm start; the QP backend gets the current plan on the new
grid as its initial guess (`Replanner._warm_start`).

Clocks: the *mission clock* (t = 0 when the mission segment began); the
current plan starts at ``plan_t0`` on it. Pure: no I/O.
"""

from __future__ import annotations

import enum
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from offboard.errors import InputError
from offboard.mission.model import Mission
from offboard.planning import (
    ClarabelSettings,
    InfeasibleMission,
    Plan,
    PlannerSettings,
    SolverFailed,
)
from offboard.planning import plan as solve_plan
from offboard.replanning.remaining_mission import (
    Remaining,
    remaining_mission,
    remaining_steps,
    rescheduled,
)
from offboard.replanning.splice import DEFAULT_BLEND, splice_start

REASONS = ("infeasible", "late", "lossy", "solver_failed", "bad_state", "outside_room")
"""Why a replan is rejected."""


OSQP_OPTIONS: tuple[tuple[str, float | bool], ...] = (
    ("eps_abs", 1e-4),
    ("eps_rel", 1e-4),
    ("polish", True),
)
"""OSQP for replans: polished (without it the N = 50 plan is 8 cm off the
exact QP optimum at qpsolvers' defaults; with it 2e-6 m, same time)."""


class Arrival(enum.Enum):
    """How a replan chooses the arrival time."""

    FIXED = "fixed"
    """Keep the mission's arrival time."""
    MIN = "min"
    """Re-minimise the remaining time at every replan."""


@dataclass(frozen=True)
class ReplanSettings:
    """How to replan in flight.

    Attributes:
        rate_hz: replans per vehicle second; the period is each one's deadline.
        arrival: FIXED or MIN (see the module docstring).
        backend: a planner backend: "clarabel" (SOCP), "qoco" (the same SOCP
            with QOCO) or "qpsolvers" (QP, warm-started).
        qp_solver: qpsolvers' solver name for the QP backend.
        blend: share of the reference-to-estimate gap closed at a switch.
        lossless_tol: largest accepted ``lossless_gap``, m/s^2.
        max_failures: rejections in a row that end the replanning.
        min_horizon_s: no replan when less than this remains, s.
        min_time_step: relative change of the remaining time tried (MIN).
        follow_horizon_s: when following a target, the arrival is this far
            ahead of the switch time, s; when that is infeasible (a target
            far away), twice and four times as far are tried.
        target_clip_m: a target at most this far outside the room is
            clipped onto its boundary (counted); farther out the replan is
            rejected as "outside_room", m.
    """

    rate_hz: float = 20.0
    arrival: Arrival = Arrival.FIXED
    backend: str = "clarabel"
    qp_solver: str = "osqp"
    blend: float = DEFAULT_BLEND
    lossless_tol: float = 1e-3
    max_failures: int = 20
    min_horizon_s: float = 0.4
    min_time_step: float = 0.02
    follow_horizon_s: float = 1.0
    target_clip_m: float = 0.5

    def __post_init__(self) -> None:
        checks = (
            ("rate_hz", self.rate_hz > 0 and math.isfinite(self.rate_hz), "> 0 Hz"),
            ("blend", 0.0 <= self.blend <= 1.0, "in [0, 1]"),
            ("lossless_tol", self.lossless_tol > 0, "> 0 m/s^2"),
            ("max_failures", self.max_failures >= 1, ">= 1"),
            ("min_horizon_s", self.min_horizon_s > 0, "> 0 s"),
            ("min_time_step", 0 < self.min_time_step < 0.5, "in (0, 0.5)"),
            ("follow_horizon_s", self.follow_horizon_s > 0, "> 0 s"),
            ("target_clip_m", self.target_clip_m >= 0, ">= 0 m"),
        )
        for name, ok, expected in checks:
            if not ok:
                raise InputError(f"replan.{name}", getattr(self, name), expected)

    @property
    def period_s(self) -> float:
        """Time between replans, vehicle s."""
        return 1.0 / self.rate_hz

    def planner(self) -> PlannerSettings:
        """The planner settings of the chosen backend.

        Clarabel and OSQP stop after one period of wall time (a replan that
        long is late anyway, and the setpoint loop waits for it): a runaway
        solve can never starve the vehicle's 0.4 s offboard-loss limit.
        """
        clarabel = ClarabelSettings(time_limit_s=self.period_s)
        options: tuple[tuple[str, float | bool], ...] = ()
        if self.qp_solver == "osqp":  # unpolished OSQP is cm off at N = 50
            options = OSQP_OPTIONS + (("time_limit", self.period_s),)
        return PlannerSettings(
            backend=self.backend, qp_solver=self.qp_solver, clarabel=clarabel,
            qp_options=options,
        )  # fmt: skip


@dataclass(frozen=True)
class ReplanResult:
    """One replan attempt.

    Attributes:
        accepted: the plan took over.
        reason: "accepted" or one of `REASONS`.
        switch_t: mission-clock time the plan starts at, s.
        latency_s: clock time the attempt took, s.
        plan: the new plan (also when rejected as late or lossy), or None.
        remaining: the remaining mission solved, or None.
        solves: planner calls spent.
    """

    accepted: bool
    reason: str
    switch_t: float
    latency_s: float
    plan: Plan | None
    remaining: Remaining | None
    solves: int


class Replanner:
    """Keeps the current plan of the mission segment and replans it.

    Args:
        mission: the flown mission (margins applied) on the mission clock.
        first_plan: its plan, starting at mission time 0.
        settings: replan settings.
        clock: the time now, s (vehicle clock in flight); measures latency.
    """

    def __init__(
        self,
        mission: Mission,
        first_plan: Plan,
        settings: ReplanSettings,
        clock: Callable[[], float],
    ):
        self.base = mission
        self.plan = first_plan
        self.plan_t0 = 0.0
        self.settings = settings
        self._planner = settings.planner()
        self._clock = clock
        self.accepted = 0
        self.rejected: Counter[str] = Counter()
        self.failures = 0
        self.latencies_s: list[float] = []
        self.clipped_final = 0
        self.clipped_start = 0
        self._prepared: set[tuple[float, int]] = set()
        self.prepared_replans = 0
        """Replans whose remaining-mission shape `prepare` had planned ahead."""

    @property
    def failed(self) -> bool:
        """``max_failures`` rejections in a row: stop and hold."""
        return self.failures >= self.settings.max_failures

    @property
    def arrival_t(self) -> float:
        """Arrival time of the current plan, mission clock, s."""
        return self.plan_t0 + self.plan.tf

    def reference(self, mission_t: float) -> tuple[np.ndarray, ...]:
        """The current plan's (position, velocity, u) at mission time ``mission_t``."""
        return self.plan.sample(mission_t - self.plan_t0)

    def switch_time(self, earliest_t: float) -> float:
        """The first node of the current plan at or after ``earliest_t``, mission s."""
        dt = self.plan.dt
        k = math.ceil((earliest_t - self.plan_t0) / dt - 1e-6)
        return self.plan_t0 + max(k, 0) * dt

    def active(self, switch_t: float) -> bool:
        """Whether a replan at ``switch_t`` has enough horizon left."""
        return self.base.tf - switch_t >= self.settings.min_horizon_s

    def replan(
        self,
        switch_t: float,
        est_position_world: np.ndarray,
        est_velocity_world: np.ndarray,
        final_position_world: np.ndarray | None = None,
        final_velocity_world: np.ndarray | None = None,
        arrival_t: float | None = None,
        deadline_s: float | None = None,
    ) -> ReplanResult:
        """Replan from the estimate at ``switch_t`` (mission clock, s).

        Args:
            switch_t: when the new plan takes over.
            est_position_world: the estimate predicted to ``switch_t``, m.
            est_velocity_world: its velocity, m/s.
            final_position_world: a new final position (a target), m.
            final_velocity_world: a new final velocity, m/s.
            arrival_t: a new arrival time, mission clock, s (a target).
            deadline_s: longest accepted latency on the clock, s (default:
                one period).
        """
        t0 = self._clock()
        deadline = self.settings.period_s if deadline_s is None else deadline_s
        ref_p, ref_v, _ = self.reference(switch_t)
        start_p, start_v = splice_start(
            ref_p, ref_v, est_position_world, est_velocity_world, self.settings.blend
        )
        base = self.base
        if arrival_t is not None:
            base = rescheduled(base, switch_t, arrival_t - switch_t)
        horizon = base.tf - switch_t
        tries = [horizon]
        steps = remaining_steps(horizon, self.plan.dt)
        counts = [steps]
        self.prepared_replans += (base.tf, steps) in self._prepared
        if self.settings.arrival is Arrival.MIN and arrival_t is None:
            step = self.settings.min_time_step  # same N: the step scales
            tries = [horizon * (1 - step), horizon, horizon * (1 + step)]
            counts = [steps] * 3
        elif arrival_t is not None:  # a target: farther arrivals if need be
            tries = [horizon, 2 * horizon, 4 * horizon]
            counts = [steps, 2 * steps, 4 * steps]
        found: Plan | None = None
        remaining: Remaining | None = None
        used = base
        reason, solves = "infeasible", 0
        u_before = self.reference(switch_t - 0.5 * self.plan.dt)[2]
        for h, n in zip(tries, counts, strict=True):
            candidate = base if h == horizon else rescheduled(base, switch_t, h)
            try:
                remaining = remaining_mission(
                    candidate, switch_t, start_p, start_v, n,
                    final_position_world, final_velocity_world, u_before,
                )  # fmt: skip
                if remaining.final_outside_m > self.settings.target_clip_m:
                    reason = "outside_room"
                    break
                solves += 1
                found = solve_plan(
                    remaining.mission, self._planner,
                    self._warm_start(switch_t, remaining.mission), diagnose=False,
                )  # fmt: skip
            except InfeasibleMission:
                continue
            except SolverFailed:
                reason = "solver_failed"
                break
            except (InputError, ValueError):
                reason = "bad_state"
                break
            used = candidate
            break
        latency = self._clock() - t0
        self.latencies_s.append(latency)
        if found is not None:
            if latency > deadline:
                reason = "late"
            elif found.lossless_gap > self.settings.lossless_tol:
                reason = "lossy"
            else:
                reason = "accepted"
        accepted = reason == "accepted"
        if accepted:
            assert remaining is not None
            self.plan, self.plan_t0, self.base = found, switch_t, used
            self.accepted += 1
            self.failures = 0
            self.clipped_final += remaining.final_clipped
            self.clipped_start += remaining.start_clipped
        else:
            self.rejected[reason] += 1
            self.failures += 1
        return ReplanResult(accepted, reason, switch_t, latency, found, remaining,
                            solves)  # fmt: skip

    def prepare(self, switch_t: float) -> bool:
        """Warm the planner for a replan at ``switch_t``, ahead of it (idle time).

        Plans the remaining mission from the current plan's own state at
        ``switch_t`` (what an undisturbed flight would replan from), so the
        planner keeps that shape's structure, solver and screened rows
        (`offboard.planning.solve.parametric`, `planning.solve.screening`): the replan
        that follows at ``switch_t`` is then a data update of it, not a
        first build. Nothing of the flight changes and the latency is not
        counted. It plans twice: the first solve of a shape solves every
        row and learns which to screen, the second sets up the screened
        program's solver. Returns whether it planned (False past the
        horizon, for a shape it already prepared, or when the tail is
        infeasible or the solver failed).
        """
        if not self.active(switch_t):
            return False
        steps = remaining_steps(self.base.tf - switch_t, self.plan.dt)
        key = (self.base.tf, steps)  # the remaining mission's shape, in effect
        if key in self._prepared:
            return False
        self._prepared.add(key)
        ref_p, ref_v, _ = self.reference(switch_t)
        u_before = self.reference(switch_t - 0.5 * self.plan.dt)[2]
        try:
            remaining = remaining_mission(
                self.base, switch_t, ref_p, ref_v, steps, None, None, u_before
            )
            for _ in range(2):
                solve_plan(remaining.mission, self._planner, None, diagnose=False)
        except (InfeasibleMission, SolverFailed, InputError, ValueError):
            return False
        return True

    def _warm_start(self, switch_t: float, m: Mission) -> np.ndarray | None:
        """The current plan on the new grid, as the QP's initial z (r, then u)."""
        if self._planner.backend != "qpsolvers":
            return None
        tau = switch_t - self.plan_t0 + np.linspace(0.0, m.tf, m.steps + 1)
        r, _, _ = self.plan.sample(tau)
        _, _, u = self.plan.sample(tau[:-1] + 0.5 * m.dt)
        return np.concatenate([r.ravel(), u.ravel()])

    def summary(self) -> dict[str, object]:
        """Accepted and rejected counts, latency statistics (ms), clips."""
        lat = np.asarray(self.latencies_s) * 1e3
        stats: dict[str, object] = {
            "accepted": self.accepted,
            "rejected": {r: self.rejected.get(r, 0) for r in REASONS},
            "attempts": len(lat),
            "prepared": self.prepared_replans,
            "clipped_final": self.clipped_final,
            "clipped_start": self.clipped_start,
        }
        if len(lat):
            stats.update(
                latency_median_ms=float(np.median(lat)),
                latency_p99_ms=float(np.percentile(lat, 99)),
                latency_max_ms=float(lat.max()),
                deadline_misses=int(np.sum(lat > 1e3 * self.settings.period_s)),
            )
        return stats
