"""An independent CVXPY oracle for the lossless-convex minimum-fuel problem.

The planner (``offboard.planning.formulation``) eliminates the velocities and
assembles the cone program by hand. This module writes the same problem the
textbook way, in the full state ``x_k = (r_k, v_k)``, with CVXPY, so the two
can be compared. Nothing here imports the planner's formulation: the node of
a waypoint and the nodes of a corridor window are recomputed from the
definitions below.

The problem, with ``dt = tf / N`` and ``a_k = u_k + g``:

    minimise    dt * sum_k sigma_k
    subject to  r_k+1 = r_k + dt v_k + dt^2/2 a_k,  v_k+1 = v_k + dt a_k
                ||u_k|| <= sigma_k,  rho1 <= sigma_k <= rho2,
                u_z,k >= sigma_k cos(tilt_max)
                room_lower <= r_k <= room_upper          (k = 0..N)
                r_0, v_0 = start,  r_N, v_N = final
                r_k[i] = w.position[i]  at k = floor(w.time / dt + 0.5)
                c.lower <= r_k <= c.upper  at the nodes with
                    ceil(c.start / dt - 1e-9) <= k <= floor(c.end / dt + 1e-9)
                ||u_k+1 - u_k|| <= jerk_max dt  (finite jerk_max only), and
                ||u_0 + g|| <= jerk_max dt if v_0 = 0, ||u_N-1 + g|| likewise

Infinite bound components and NaN waypoint components are dropped.

Two CVXPY formulations (`solve_loop`, one constraint per time step, and
`solve_vectorised`, one constraint per block) and a numpy-only constraint
check (`residuals`) are provided.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import cvxpy as cp
import numpy as np

from offboard.mission.model import Mission

_EPS_T = 1e-9
"""Tolerance (in units of dt) when deciding whether a node is in a window."""


@dataclass(frozen=True)
class OracleSolution:
    """One CVXPY solve of a mission.

    Attributes:
        status: CVXPY's status string (``"optimal"``, ``"infeasible"``, ...).
        objective: ``dt * sum(sigma)`` as CVXPY reports it (inf if infeasible).
        position: r_k, (N+1, 3), m (NaN if no solution).
        velocity: v_k, (N+1, 3), m/s (NaN if no solution).
        accel: commanded acceleration u_k, (N, 3), m/s^2 (NaN if no solution).
        sigma: slack sigma_k, (N,), m/s^2 (NaN if no solution).
        setup_s: wall time to build the variables, constraints and Problem, s.
        solve_s: wall time of ``Problem.solve`` (CVXPY compilation included), s.
        iterations: solver iterations, if the solver reports them.
        solver_s: the solver's own solve time, if it reports one, s.

    """

    status: str
    objective: float
    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray
    sigma: np.ndarray
    setup_s: float
    solve_s: float
    iterations: int | None = None
    solver_s: float | None = None


def waypoint_node(time_s: float, dt: float) -> int:
    """Return the node of a waypoint at ``time_s``: ``floor(time_s / dt + 0.5)``."""
    return int(math.floor(time_s / dt + 0.5))


def window_nodes(start: float, end: float, dt: float, steps: int) -> range:
    """Nodes k in ``0..steps`` with ``start <= k dt <= end`` (to rounding)."""
    lo = max(0, math.ceil(start / dt - _EPS_T))
    hi = min(steps, math.floor(end / dt + _EPS_T))
    return range(lo, hi + 1)


def _finite(bound: np.ndarray) -> np.ndarray:
    """Return the indices of the finite components of a bound."""
    return np.flatnonzero(np.isfinite(np.asarray(bound, dtype=float)))


def _fixed(position: np.ndarray) -> np.ndarray:
    """Return the indices of the non-NaN components of a waypoint."""
    return np.flatnonzero(~np.isnan(np.asarray(position, dtype=float)))


def _value(expr: cp.Expression | None, shape: tuple[int, ...]) -> np.ndarray:
    """Return the value of ``expr`` as a float array, NaN when there is none."""
    if expr is None or expr.value is None:
        return np.full(shape, np.nan)
    return np.asarray(expr.value, dtype=float).reshape(shape)


def _solve(
    prob: cp.Problem, solver: str
) -> tuple[str, float, float, int | None, float | None]:
    """Solve ``prob``; (status, objective, solve_s, iterations, solver_s)."""
    t0 = time.perf_counter()
    prob.solve(solver=solver)
    solve_s = time.perf_counter() - t0
    stats = prob.solver_stats
    iterations = None if stats is None else stats.num_iters
    solver_s = None if stats is None else stats.solve_time
    value = prob.value
    objective = math.nan if value is None else float(value)
    return str(prob.status), objective, solve_s, iterations, solver_s


def solve_loop(mission: Mission, solver: str = cp.CLARABEL) -> OracleSolution:
    """Solve ``mission`` the way a typical user writes it: one step at a time.

    One CVXPY variable per node and quantity (r_k, v_k, u_k, sigma_k) and the
    constraints appended in a Python loop over k. A fresh Problem is built
    on every call.
    """
    t0 = time.perf_counter()
    m = mission
    n, dt = m.steps, m.dt
    g = np.asarray(m.gravity, dtype=float)
    v_lim = m.vehicle
    cos_tilt = math.cos(v_lim.tilt_max)

    r = [cp.Variable(3, name=f"r{k}") for k in range(n + 1)]
    v = [cp.Variable(3, name=f"v{k}") for k in range(n + 1)]
    u = [cp.Variable(3, name=f"u{k}") for k in range(n)]
    sigma = [cp.Variable(name=f"sigma{k}") for k in range(n)]

    cons: list[cp.Constraint] = [
        r[0] == m.start_position,
        v[0] == m.start_velocity,
        r[n] == m.final_position,
        v[n] == m.final_velocity,
    ]
    for k in range(n):
        a = u[k] + g
        cons.append(r[k + 1] == r[k] + dt * v[k] + (dt * dt / 2) * a)
        cons.append(v[k + 1] == v[k] + dt * a)
        cons.append(cp.norm(u[k], 2) <= sigma[k])
        cons.append(sigma[k] >= v_lim.rho1)
        cons.append(sigma[k] <= v_lim.rho2)
        cons.append(u[k][2] >= cos_tilt * sigma[k])

    lo, up = _finite(m.room_lower), _finite(m.room_upper)
    for k in range(n + 1):
        for i in lo:
            cons.append(r[k][i] >= m.room_lower[i])
        for i in up:
            cons.append(r[k][i] <= m.room_upper[i])

    for w in m.waypoints:
        k = waypoint_node(w.time, dt)
        for i in _fixed(w.position):
            cons.append(r[k][i] == w.position[i])

    for c in m.corridors:
        lo, up = _finite(c.lower), _finite(c.upper)
        for k in window_nodes(c.start, c.end, dt, n):
            for i in lo:
                cons.append(r[k][i] >= c.lower[i])
            for i in up:
                cons.append(r[k][i] <= c.upper[i])

    if math.isfinite(v_lim.jerk_max):  # hover before a start / after an end at rest
        step = v_lim.jerk_max * dt
        cons += [cp.norm(u[k + 1] - u[k], 2) <= step for k in range(n - 1)]
        if not np.any(m.start_velocity):
            cons.append(cp.norm(u[0] + m.gravity, 2) <= step)
        if not np.any(m.final_velocity):
            cons.append(cp.norm(u[n - 1] + m.gravity, 2) <= step)

    prob = cp.Problem(cp.Minimize(dt * cp.sum(cp.hstack(sigma))), cons)
    setup_s = time.perf_counter() - t0

    status, objective, solve_s, iterations, solver_s = _solve(prob, solver)
    return OracleSolution(
        status=status,
        objective=objective,
        position=np.stack([_value(x, (3,)) for x in r]),
        velocity=np.stack([_value(x, (3,)) for x in v]),
        accel=np.stack([_value(x, (3,)) for x in u]),
        sigma=np.array([_value(x, ()) for x in sigma]).reshape(n),
        setup_s=setup_s,
        solve_s=solve_s,
        iterations=iterations,
        solver_s=solver_s,
    )


def solve_vectorised(mission: Mission, solver: str = cp.CLARABEL) -> OracleSolution:
    """Solve ``mission`` with matrix variables and one constraint per block.

    ``X`` is (N+1, 6) with rows ``x_k = (r_k, v_k)``, ``U`` is (N, 3) and
    ``sigma`` (N,). The dynamics are ``x_k+1 = A x_k + B (u_k + g)`` on
    slices of ``X``; the cones are ``cp.norm(U, 2, axis=1) <= sigma``. A fresh
    Problem is built on every call.
    """
    t0 = time.perf_counter()
    m = mission
    n, dt = m.steps, m.dt
    g = np.asarray(m.gravity, dtype=float)
    v_lim = m.vehicle
    eye, zero = np.eye(3), np.zeros((3, 3))
    a_mat = np.block([[eye, dt * eye], [zero, eye]])
    b_mat = np.vstack([(dt * dt / 2) * eye, dt * eye])

    x = cp.Variable((n + 1, 6), name="X")
    u = cp.Variable((n, 3), name="U")
    sigma = cp.Variable(n, name="sigma")
    r = x[:, :3]

    cons: list[cp.Constraint] = [
        x[0] == np.concatenate([m.start_position, m.start_velocity]),
        x[n] == np.concatenate([m.final_position, m.final_velocity]),
        x[1:] == x[:-1] @ a_mat.T + (u + np.tile(g, (n, 1))) @ b_mat.T,
        cp.norm(u, 2, axis=1) <= sigma,
        sigma >= v_lim.rho1,
        sigma <= v_lim.rho2,
        u[:, 2] >= math.cos(v_lim.tilt_max) * sigma,
    ]
    cons += _box(r, m.room_lower, m.room_upper)

    for w in m.waypoints:
        k = waypoint_node(w.time, dt)
        fixed = _fixed(w.position)
        cons.append(r[k, fixed] == w.position[fixed])

    for c in m.corridors:
        nodes = window_nodes(c.start, c.end, dt, n)
        if len(nodes) > 0:
            cons += _box(r[nodes.start : nodes.stop], c.lower, c.upper)

    prob = cp.Problem(cp.Minimize(dt * cp.sum(sigma)), cons)
    setup_s = time.perf_counter() - t0

    status, objective, solve_s, iterations, solver_s = _solve(prob, solver)
    state = _value(x, (n + 1, 6))
    return OracleSolution(
        status=status,
        objective=objective,
        position=state[:, :3],
        velocity=state[:, 3:],
        accel=_value(u, (n, 3)),
        sigma=_value(sigma, (n,)),
        setup_s=setup_s,
        solve_s=solve_s,
        iterations=iterations,
        solver_s=solver_s,
    )


def _box(r: cp.Expression, lower: np.ndarray, upper: np.ndarray) -> list[cp.Constraint]:
    """``lower <= r <= upper`` row-wise on (K, 3) ``r``, infinite ones dropped."""
    cons: list[cp.Constraint] = []
    lo, up = _finite(lower), _finite(upper)
    if len(lo) > 0:
        cons.append(r[:, lo] >= np.tile(lower[lo], (r.shape[0], 1)))
    if len(up) > 0:
        cons.append(r[:, up] <= np.tile(upper[up], (r.shape[0], 1)))
    return cons


def _box_violation(r: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """Worst ``max(0, lower - r, r - upper)`` over (K, 3) ``r``, finite bounds."""
    worst = 0.0
    if r.size == 0:
        return worst
    lo, up = _finite(lower), _finite(upper)
    if len(lo) > 0:
        worst = max(worst, float(np.max(lower[lo] - r[:, lo])))
    if len(up) > 0:
        worst = max(worst, float(np.max(r[:, up] - upper[up])))
    return worst


def _pos(values: np.ndarray) -> float:
    """``max(0, max(values))``, 0.0 for an empty array."""
    return max(0.0, float(np.max(values))) if np.size(values) > 0 else 0.0


def _abs(values: np.ndarray) -> float:
    """``max |values|``, 0.0 for an empty array."""
    return float(np.max(np.abs(values))) if np.size(values) > 0 else 0.0


def residuals(
    mission: Mission,
    position: np.ndarray,
    velocity: np.ndarray,
    accel: np.ndarray,
    sigma: np.ndarray,
) -> dict[str, float]:
    """Worst violation of each constraint group of ``mission``, numpy only.

    Args:
        mission: the problem.
        position: r_k, (N+1, 3).
        velocity: v_k, (N+1, 3).
        accel: u_k, (N, 3).
        sigma: sigma_k, (N,).

    Returns:
        ``{group: violation}`` with the groups ``"dynamics_position"``,
        ``"dynamics_velocity"``, ``"start"``, ``"final"``, ``"thrust_min"``,
        ``"thrust_max"``, ``"pointing"``, ``"lcvx_norm"``, ``"room"``, one
        ``"waypoint[j]"`` per waypoint, one ``"corridor[j]"`` per corridor
        and, with a finite ``jerk_max``, ``"thrust_rate"``.
        Equalities give the largest absolute error, inequalities the largest
        ``max(0, amount violated)``; 0.0 means satisfied.

    """
    m = mission
    n, dt = m.steps, m.dt
    r = np.asarray(position, dtype=float).reshape(n + 1, 3)
    v = np.asarray(velocity, dtype=float).reshape(n + 1, 3)
    u = np.asarray(accel, dtype=float).reshape(n, 3)
    s = np.asarray(sigma, dtype=float).reshape(n)
    a = u + np.asarray(m.gravity, dtype=float)
    veh = m.vehicle

    out: dict[str, float] = {
        "dynamics_position": _abs(r[1:] - (r[:-1] + dt * v[:-1] + dt * dt / 2 * a)),
        "dynamics_velocity": _abs(v[1:] - (v[:-1] + dt * a)),
        "start": max(_abs(r[0] - m.start_position), _abs(v[0] - m.start_velocity)),
        "final": max(_abs(r[n] - m.final_position), _abs(v[n] - m.final_velocity)),
        "thrust_min": _pos(veh.rho1 - s),
        "thrust_max": _pos(s - veh.rho2),
        "pointing": _pos(s * math.cos(veh.tilt_max) - u[:, 2]),
        "lcvx_norm": _pos(np.linalg.norm(u, axis=1) - s),
        "room": _box_violation(r, m.room_lower, m.room_upper),
    }
    for j, w in enumerate(m.waypoints):
        k = waypoint_node(w.time, dt)
        fixed = _fixed(w.position)
        out[f"waypoint[{j}]"] = _abs(r[k, fixed] - w.position[fixed])
    for j, c in enumerate(m.corridors):
        nodes = window_nodes(c.start, c.end, dt, n)
        out[f"corridor[{j}]"] = _box_violation(
            r[nodes.start : nodes.stop], c.lower, c.upper
        )
    if math.isfinite(veh.jerk_max):
        steps = list(np.diff(u, axis=0))
        if not np.any(m.start_velocity):
            steps.append(u[0] + m.gravity)
        if not np.any(m.final_velocity):
            steps.append(u[-1] + m.gravity)
        out["thrust_rate"] = _pos(np.linalg.norm(steps, axis=1) - veh.jerk_max * dt)
    return out
