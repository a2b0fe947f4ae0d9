"""The lossless-convex minimum-fuel problem as a sparse conic program.

Thesis problems 5 and 6 combined, with the exact zero-order hold: with
``a_k = u_k + g`` held on ``[t_k, t_k+1)``,

    r_k+1 = r_k + dt v_k + dt^2/2 a_k,     v_k+1 = v_k + dt a_k

(the thesis prints ``B = [I dt^2/2; I]``; the exact hold has ``I dt``).

Velocities are eliminated: the two equations give the exact second
difference ``r_k+2 - 2 r_k+1 + r_k = dt^2/2 (a_k + a_k+1)``, and the fixed
start and final velocities become one equation each. The program has the
variables ``z = [r_0..r_N, u_0..u_N-1, sigma_0..sigma_N-1]`` (7N + 3) instead
of 10N + 6, which makes Clarabel's KKT system about a third smaller; the
velocities are recovered exactly afterwards (`velocities_from_positions`).

Constraints (block names in quotes): "start", "start_velocity",
"dynamics", "final_velocity", "final", one "waypoint[j]" per waypoint,
"room" at the interior nodes, one "corridor[j]" per corridor,
"thrust_min" (sigma >= rho1), "thrust_max" (sigma <= rho2),
"pointing" (u_z >= sigma cos theta), "lcvx_norm" (||u_k|| <= sigma_k) and,
with a finite ``jerk_max``, "thrust_rate" (``||u_k+1 - u_k|| <= jerk_max dt``,
and ``u`` within ``jerk_max dt`` of hover at an end at rest). Infinite
("free") bounds are dropped. Objective: ``dt * sum(sigma)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.duplicates import distinct_corridors, distinct_waypoints
from offboard.planning.grid import waypoint_node, window_nodes, window_span
from offboard.planning.program import (
    Block,
    Cone,
    ConeProgram,
    assemble,
    block,
    scaled_term,
    term,
)
from offboard.planning.solve.condensing import Elimination


@dataclass(frozen=True)
class Layout:
    """Where each quantity sits in the decision vector z.

    ``r`` occupies ``[0, 3(N+1))`` node-major, ``u`` the next ``3N``, and
    ``sigma`` (when present) the last ``N``.
    """

    steps: int
    with_sigma: bool = True

    @property
    def u0(self) -> int:
        """Index of u_0,x."""
        return 3 * (self.steps + 1)

    @property
    def sigma0(self) -> int:
        """Index of sigma_0."""
        return self.u0 + 3 * self.steps

    @property
    def n(self) -> int:
        """Number of variables."""
        return self.sigma0 + (self.steps if self.with_sigma else 0)

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(positions (N+1, 3), accelerations u (N, 3), sigma (N,) or empty)."""
        r = z[: self.u0].reshape(-1, 3)
        u = z[self.u0 : self.sigma0].reshape(-1, 3)
        return r, u, z[self.sigma0 : self.n]


H, COS_TILT = 1, 2
"""Codes of the program's data coefficients (`scaled_term`): ``dt^2/2`` and
``cos(tilt_max)``; every other entry of ``A`` is a constant."""


def coefficients(m: Mission) -> np.ndarray:
    """The coefficient values by code: ``[1, dt^2/2, cos(tilt_max)]``."""
    return np.array([1.0, 0.5 * m.dt * m.dt, math.cos(m.vehicle.tilt_max)])


def dynamics_blocks(m: Mission, lay: Layout) -> list[Block]:
    """Start, final and second-difference rows: the exact ZOH, v eliminated."""
    n = m.steps
    h = 0.5 * m.dt * m.dt
    i3 = np.arange(3)
    last_r, last_u = 3 * n, lay.u0 + 3 * (n - 1)
    k = np.arange(3 * (n - 1))  # rows of the second differences, k-major
    node3 = np.repeat(np.arange(1, n), 3)
    return [
        block("start", Cone.ZERO, [term(i3, i3, 1.0)], block_rhs(m, "start"),
              np.zeros(3, int), "start"),
        block(
            "start_velocity", Cone.ZERO,
            [term(i3, i3 + 3, 1.0), term(i3, i3, -1.0),
             scaled_term(i3, lay.u0 + i3, -1.0, H, h)],
            block_rhs(m, "start_velocity"), np.zeros(3, int), "start",
        ),
        block(
            "dynamics", Cone.ZERO,
            [term(k, k + 6, 1.0), term(k, k + 3, -2.0), term(k, k, 1.0),
             scaled_term(k, lay.u0 + k, -1.0, H, h),
             scaled_term(k, lay.u0 + k + 3, -1.0, H, h)],
            block_rhs(m, "dynamics"), node3, "dynamics",
        ),
        block(
            "final_velocity", Cone.ZERO,
            [term(i3, last_r + i3, 1.0), term(i3, last_r - 3 + i3, -1.0),
             scaled_term(i3, last_u + i3, 1.0, H, h)],
            block_rhs(m, "final_velocity"), np.full(3, n), "final",
        ),
        block("final", Cone.ZERO, [term(i3, last_r + i3, 1.0)],
              block_rhs(m, "final"), np.full(3, n), "final"),
    ]  # fmt: skip


def condensing_elimination(p: ConeProgram, block_nodes: int) -> Elimination | None:
    """What blocks of ``block_nodes`` nodes eliminate from ``p`` (`condensing`).

    Nodes ``2..N`` are split in blocks starting at multiples of
    ``block_nodes``; the first two positions of each block are kept (they
    carry its position and velocity), the others are eliminated through the
    "dynamics" rows that fix them (row ``3 k + d`` fixes ``r_k+2`` along
    ``d``), a lower-triangular block of 1, -2, 1. A position ``j`` nodes into
    its block becomes a combination of the block's two kept positions and
    ``j`` inputs on its axis. The inputs (``u``,
    ``sigma``: every column after the positions) are the time-scaled ones.
    None when the program has no dynamics rows (a diagnosis probe without
    them) or the blocks are too short to eliminate anything.
    """
    if block_nodes < 3 or "dynamics" not in {s.name for s in p.spans}:
        return None
    span = p.span("dynamics")
    steps = (span.stop - span.start) // 3 + 1
    node = np.arange(2, steps + 1)
    node = node[node % block_nodes >= 2]
    axis = np.arange(3)
    rows = span.start + (3 * (node[:, None] - 2) + axis).ravel()
    cols = (3 * node[:, None] + axis).ravel()
    inputs = np.arange(p.shape[1]) >= Layout(steps).u0
    # r at offset j of its block: the block's two kept r and j inputs, one axis
    spread = np.repeat(node % block_nodes + 2, 3)
    return Elimination(rows, cols, inputs, spread)


def waypoint_blocks(m: Mission) -> list[Block]:
    """One equality block per distinct waypoint on its fixed components.

    A copy of an earlier waypoint (same node and position) adds no block
    (`distinct_waypoints`).
    """
    blocks = []
    for j in distinct_waypoints(m):
        w = m.waypoints[j]
        k = waypoint_node(w.time, m.dt)
        comps = np.flatnonzero(~np.isnan(w.position))
        rows = np.arange(len(comps))
        blocks.append(
            block(
                f"waypoint[{j}]", Cone.ZERO, [term(rows, 3 * k + comps, 1.0)],
                _waypoint_rhs(m, j), np.full(len(comps), k), f"waypoint[{j}]",
            )
        )  # fmt: skip
    return blocks


def box_block(
    name: str, nodes: np.ndarray, lower: np.ndarray, upper: np.ndarray
) -> Block:
    """``lower <= r_k <= upper`` at ``nodes``, infinite components dropped."""
    up, lo = np.flatnonzero(np.isfinite(upper)), np.flatnonzero(np.isfinite(lower))
    cols_up = (3 * nodes[:, None] + up[None, :]).ravel()
    cols_lo = (3 * nodes[:, None] + lo[None, :]).ravel()
    n_up = len(cols_up)
    rows = np.arange(n_up + len(cols_lo))
    b = _box_rhs(len(nodes), lower, upper)
    node = np.concatenate([np.repeat(nodes, len(up)), np.repeat(nodes, len(lo))])
    terms = [term(rows[:n_up], cols_up, 1.0), term(rows[n_up:], cols_lo, -1.0)]
    return block(name, Cone.NONNEG, terms, b, node, name)


def region_blocks(m: Mission) -> list[Block]:
    """Room bounds at the interior nodes and distinct corridors in their windows.

    The end nodes are fixed, and the mission checks they are in the room. A
    copy of an earlier corridor adds no block (`distinct_corridors`).
    """
    blocks = [box_block("room", np.arange(1, m.steps), m.room_lower, m.room_upper)]
    for j in distinct_corridors(m):
        c = m.corridors[j]
        nodes = window_nodes(c.start, c.end, m.dt, m.steps)
        blocks.append(box_block(f"corridor[{j}]", nodes, c.lower, c.upper))
    return blocks


def path_blocks(m: Mission, lay: Layout) -> list[Block]:
    """Every constraint that involves only positions and u (both backends)."""
    return dynamics_blocks(m, lay) + waypoint_blocks(m) + region_blocks(m)


def thrust_blocks(m: Mission, lay: Layout) -> list[Block]:
    """The relaxed thrust set: rho1 <= sigma <= rho2, pointing, ||u|| <= sigma."""
    n = m.steps
    k = np.arange(n)
    sig = lay.sigma0 + k
    uz = lay.u0 + 3 * k + 2
    soc_rows = np.arange(4 * n)
    soc_cols = np.column_stack([sig, lay.u0 + 3 * k, lay.u0 + 3 * k + 1, uz]).ravel()
    cos_tilt = math.cos(m.vehicle.tilt_max)
    return [
        block("thrust_min", Cone.NONNEG, [term(k, sig, -1.0)],
              block_rhs(m, "thrust_min"), k, "thrust_min"),
        block("thrust_max", Cone.NONNEG, [term(k, sig, 1.0)],
              block_rhs(m, "thrust_max"), k, "thrust_max"),
        block("pointing", Cone.NONNEG,
              [scaled_term(k, sig, 1.0, COS_TILT, cos_tilt), term(k, uz, -1.0)],
              np.zeros(n), k, "pointing"),
        block("lcvx_norm", Cone.SOC, [term(soc_rows, soc_cols, -1.0)],
              np.zeros(4 * n), np.repeat(k, 4), "lcvx_norm", soc_dim=4),
    ]  # fmt: skip


@dataclass(frozen=True)
class ThrustSteps:
    """The thrust steps a jerk limit bounds: ``step = D u + offset``.

    ``D`` as COO triplets over (3 P, 3 N): rows step-major (x, y, z of
    step p at 3 p .. 3 p + 2), columns the inputs ``u`` in `Layout` order
    from ``u_0``; ``offset`` (3 P,), m/s^2; ``node`` (P,), each step's node.
    """

    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    offset: np.ndarray
    node: np.ndarray


def thrust_rate_steps(m: Mission) -> ThrustSteps:
    """One step per pair of neighbouring inputs, ``u_k+1 - u_k``, and the ends.

    An end at rest joins a hover (``u = -g``): the first and last inputs
    are held within one step's change of it, so the plan joins the segments
    before and after it without a step in the thrust vector. A given
    ``Mission.start_accel`` (a replan) replaces the hover at the start.
    """
    n, hover = m.steps, -m.gravity
    k = np.arange(n - 1)
    pairs = [(k, k + 1, k)]  # (minus column, plus column, node); -1: none
    offsets = [np.zeros((n - 1, 3))]
    if m.start_accel is not None or not np.any(m.start_velocity):
        start_u = hover if m.start_accel is None else m.start_accel
        pairs.insert(0, (np.array([-1]), np.array([0]), np.array([0])))
        offsets.insert(0, -start_u[None, :])
    if not np.any(m.final_velocity):
        pairs.append((np.array([n - 1]), np.array([-1]), np.array([n - 1])))
        offsets.append(hover[None, :])
    minus, plus, node = (np.concatenate(x) for x in zip(*pairs, strict=True))
    step = np.arange(len(node))
    cols = np.concatenate([plus, minus])
    vals = np.concatenate([np.ones(len(node)), -np.ones(len(node))])
    used = cols >= 0
    step, cols, vals = np.tile(step, 2)[used], cols[used], vals[used]
    axis = np.arange(3)
    return ThrustSteps(
        rows=(3 * step[:, None] + axis).ravel(),
        cols=(3 * cols[:, None] + axis).ravel(),
        vals=np.repeat(vals, 3),
        offset=np.concatenate(offsets).ravel(),
        node=node,
    )


def thrust_rate_block(m: Mission, lay: Layout) -> Block:
    """``||step_p|| <= jerk_max dt`` (`thrust_rate_steps`), one 4-cone per step."""
    d = thrust_rate_steps(m)

    def in_cone(r: np.ndarray) -> np.ndarray:  # step row -> row of cone (c, step)
        return 4 * (r // 3) + 1 + r % 3

    terms = [(in_cone(d.rows), lay.u0 + d.cols, -d.vals)]
    return block("thrust_rate", Cone.SOC, terms, _thrust_rate_rhs(m, d),
                 np.repeat(d.node, 4), "thrust_rate", soc_dim=4)  # fmt: skip


def _thrust_rate_rhs(m: Mission, d: ThrustSteps | None = None) -> np.ndarray:
    """``b`` of the thrust-rate cones: ``(jerk_max dt, offset_p)`` per step."""
    d = thrust_rate_steps(m) if d is None else d
    b = np.zeros(4 * len(d.node))
    b[0::4] = m.vehicle.jerk_max * m.dt
    b.reshape(-1, 4)[:, 1:] = d.offset.reshape(-1, 3)
    return b


def _box_rhs(count: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``b`` of `box_block` at ``count`` nodes: the finite uppers, then -lowers."""
    up, lo = upper[np.isfinite(upper)], lower[np.isfinite(lower)]
    return np.concatenate([np.tile(up, count), np.tile(-lo, count)])


def _waypoint_rhs(m: Mission, j: int) -> np.ndarray:
    """``b`` of waypoint ``j``: its fixed components, m."""
    w = m.waypoints[j].position
    return w[~np.isnan(w)]


def _corridor_rhs(m: Mission, j: int) -> np.ndarray:
    """``b`` of corridor ``j`` over the nodes of its window, m."""
    c = m.corridors[j]
    first, last = window_span(c.start, c.end, m.dt, m.steps)
    count = max(0, last - first + 1)
    return _box_rhs(count, c.lower, c.upper)


def _fixed_rhs(m: Mission, name: str) -> np.ndarray:
    """``b`` of the block ``name`` that is neither a waypoint nor a corridor."""
    n, dt, g = m.steps, m.dt, m.gravity
    h = 0.5 * dt * dt
    v = m.vehicle
    if name == "start":
        return m.start_position
    if name == "start_velocity":
        return dt * m.start_velocity + h * g
    if name == "dynamics":
        return np.tile(2 * h * g, n - 1)
    if name == "final_velocity":
        return dt * m.final_velocity - h * g
    if name == "final":
        return m.final_position
    if name == "room":
        return _box_rhs(n - 1, m.room_lower, m.room_upper)
    if name == "thrust_min":
        return np.full(n, -v.rho1)
    if name == "thrust_max":
        return np.full(n, v.rho2)
    if name == "pointing":
        return np.zeros(n)
    if name == "lcvx_norm":
        return np.zeros(4 * n)
    if name == "thrust_rate":
        return _thrust_rate_rhs(m)
    raise KeyError(f"no constraint block named {name!r}")


def block_rhs(m: Mission, name: str) -> np.ndarray:
    """The right-hand side ``b`` of the block ``name`` of ``m``'s program.

    The one place each block's ``b`` is computed: the builders call it,
    and so does a cached program (`offboard.planning.solve.parametric`) that
    keeps the sparsity and takes only new data.
    """
    if name.startswith("waypoint["):
        return _waypoint_rhs(m, int(name[9:-1]))
    if name.startswith("corridor["):
        return _corridor_rhs(m, int(name[9:-1]))
    return _fixed_rhs(m, name)


def socp_blocks(m: Mission, exclude: Iterable[str] = ()) -> list[Block]:
    """The blocks of the minimum-fuel SOCP of ``m``, the groups in ``exclude`` out."""
    lay = Layout(m.steps)
    dropped = set(exclude)
    blocks = path_blocks(m, lay) + thrust_blocks(m, lay)
    if math.isfinite(m.vehicle.jerk_max):
        blocks.append(thrust_rate_block(m, lay))
    return [b for b in blocks if b.group not in dropped]


def socp_cost(m: Mission) -> np.ndarray:
    """The SOCP's linear cost ``q``: ``dt`` on every sigma (fuel ``dt sum sigma``)."""
    lay = Layout(m.steps)
    q = np.zeros(lay.n)
    q[lay.sigma0 :] = m.dt
    return q


def build_program(m: Mission, exclude: Iterable[str] = ()) -> ConeProgram:
    """The minimum-fuel SOCP of ``m``, without the block groups in ``exclude``.

    ``exclude`` lets a diagnosis ask "is it feasible without this waypoint?".
    """
    return assemble(socp_blocks(m, exclude), socp_cost(m))


def socp_shape(m: Mission, exclude: Iterable[str] = ()) -> tuple:
    """What fixes the sparsity of ``build_program(m, exclude)``, hashable.

    Two missions with equal shapes have programs that differ only in data
    (``b``, ``q`` and the coefficient entries of ``A``): the same steps, the
    same distinct waypoints on the same nodes with the same free components,
    the same distinct corridors on the same nodes with the same finite
    bounds, the same finite room bounds, the same thrust-rate steps.
    """
    n, dt = m.steps, m.dt
    waypoints = tuple(
        (j, waypoint_node(m.waypoints[j].time, dt),
         np.isnan(m.waypoints[j].position).tobytes())
        for j in distinct_waypoints(m)
    )  # fmt: skip
    corridors = []
    for j in distinct_corridors(m):
        c = m.corridors[j]
        lo, hi = window_span(c.start, c.end, dt, n)
        first, count = (lo, hi - lo + 1) if lo <= hi else (0, 0)
        finite = np.isfinite(np.concatenate([c.lower, c.upper])).tobytes()
        corridors.append((j, first, count, finite))
    room = np.isfinite(np.concatenate([m.room_lower, m.room_upper])).tobytes()
    rate = None
    if math.isfinite(m.vehicle.jerk_max):
        start_held = m.start_accel is not None or not np.any(m.start_velocity)
        rate = (start_held, not np.any(m.final_velocity))
    return (n, waypoints, tuple(corridors), room, rate, frozenset(exclude))


def velocities_from_positions(
    m: Mission, position: np.ndarray, accel: np.ndarray
) -> np.ndarray:
    """Exact ZOH velocities (N+1, 3) from positions and u, m/s.

    ``dt v_k = r_k+1 - r_k - dt^2/2 a_k`` for k < N and
    ``v_N = v_N-1 + dt a_N-1``, with ``a = u + g``.
    """
    dt = m.dt
    a = accel + m.gravity
    v = np.empty_like(position)
    v[:-1] = (np.diff(position, axis=0) - 0.5 * dt * dt * a) / dt
    v[-1] = v[-2] + dt * a[-1]
    return v
