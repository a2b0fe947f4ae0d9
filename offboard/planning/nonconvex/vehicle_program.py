"""One vehicle's convex subproblem of the decomposed swarm SCP, and its solve.

`VehicleProgram` holds a vehicle's lossless-convex SOCP (`build_program`:
its own dynamics, thrust cone and tilt, the room, its waypoints), built
once and split into its zero, nonnegative and second-order-cone rows. Each
SCP iteration adds, as nonnegative rows:

- the vehicle's share of its keep-out half-spaces (obstacles and the
  neighbours' separation, `offboard.planning.nonconvex.shares`), each
  pushed out by the solution's own ZOH bulge on its interval (one
  second-order cone per interval, `Rows`) and softened by one slack per
  keep-out interval charged ``slack_weight`` per metre;
- a per-axis trust region ``|r_k - r_k,ref| <= radius`` at the interior
  nodes (none when ``radius`` is inf: the first, free solve);
- the slacks' signs.

`solve_tasks` solves a batch of `Task` s against a `Workspace` (the
missions and their cached `VehicleProgram` s). It is what a worker of the
executor runs (`offboard.planning.nonconvex.executors`): module-level and
picklable, with the workspace of a worker process set up once by
`init_worker` and reused for every iteration of the plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from offboard.mission.model import Mission
from offboard.planning.backends.clarabel_ import ClarabelSettings, solve_clarabel
from offboard.planning.formulation import Layout, build_program
from offboard.planning.program import BlockSpan, Cone, ConeProgram


@dataclass(frozen=True)
class Rows:
    """A vehicle's keep-out rows, with the ZOH bulge of its own solution (world, SI).

    Row ``k`` holds ``normal . r[node] >= offset + beta[interval]`` with
    ``beta_j >= |u_j + g| dt^2 / 8`` (a second-order cone per interval): a
    half-space on a node of the interval, pushed out by how far the
    vehicle's own ZOH parabola can bulge from its chord on that interval,
    ``|a| dt^2 / 8`` with ``a = u + g``. For a pair the two vehicles' bulges
    add up to at least the relative one (``|a_i - a_j| <= |a_i| + |a_j|``),
    so the rows bound the continuous-time distance whatever u the solution
    takes. ``group`` numbers the keep-out intervals 0..G-1; the (up to two)
    rows of one interval share a slack.
    """

    node: np.ndarray
    interval: np.ndarray
    normal: np.ndarray
    offset: np.ndarray
    group: np.ndarray

    @staticmethod
    def empty() -> Rows:
        """No rows."""
        i = np.zeros(0, int)
        return Rows(i, i, np.zeros((0, 3)), np.zeros(0), i)

    @property
    def size(self) -> int:
        """Number of rows."""
        return len(self.offset)

    @property
    def groups(self) -> int:
        """Number of slacks (intervals with rows)."""
        return int(self.group.max()) + 1 if self.size else 0


@dataclass(frozen=True)
class Task:
    """One vehicle's subproblem of one SCP iteration.

    Attributes:
        vehicle: index of the vehicle in the swarm.
        reference: positions of the reference (N+1, 3), m (trust centre).
        rows: its keep-out half-spaces.
        radius_m: trust radius per axis, m (inf: no trust region).
        slack_weight: cost of a metre of slack, (m/s)/m.
    """

    vehicle: int
    reference: np.ndarray
    rows: Rows
    radius_m: float
    slack_weight: float


@dataclass(frozen=True)
class Outcome:
    """What solving a `Task` gave.

    Attributes:
        vehicle: index of the vehicle.
        feasible: the solver found a solution (else the arrays are NaN).
        position: r (N+1, 3), m.
        accel: u (N, 3), m/s^2.
        sigma: (N,), m/s^2.
        slack_m: sum of the keep-out slacks, m.
        objective: fuel + slack_weight * slack_m, m/s.
        iterations: interior-point iterations.
        solve_s: build + setup + solve wall time, s.
    """

    vehicle: int
    feasible: bool
    position: np.ndarray
    accel: np.ndarray
    sigma: np.ndarray
    slack_m: float
    objective: float
    iterations: int
    solve_s: float


_Part = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""COO triplets (rows, cols, vals) of a row block, rows block-local, and its b."""


def _triplets(a: sp.spmatrix, b: np.ndarray) -> _Part:
    coo = a.tocoo()
    return coo.row.astype(np.int64), coo.col.astype(np.int64), coo.data, b


class VehicleProgram:
    """A vehicle's SOCP split by cone, ready for each iteration's rows.

    The base program, the trust region's rows and the bulge cones are kept
    as COO triplets; an iteration's program is one concatenation of them
    with the keep-out rows and a single conversion to CSC.
    """

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        base = build_program(mission)
        self.width = base.shape[1]
        z, nn = base.n_zero, base.n_zero + base.n_nonneg
        self.zero = _triplets(base.A[:z], base.b[:z])
        self.nonneg = _triplets(base.A[z:nn], base.b[z:nn])
        self.soc = _triplets(base.A[nn:], base.b[nn:])
        self.sizes = (z, nn - z, base.shape[0] - nn)
        self.soc_dims = base.soc_dims
        self.q = base.q
        steps = mission.steps
        cols = (3 * np.arange(1, steps)[:, None] + np.arange(3)[None, :]).ravel()
        t = len(cols)
        self.trust_rows = 2 * t
        self.trust = (np.arange(2 * t), np.concatenate([cols, cols]),
                      np.concatenate([np.ones(t), -np.ones(t)]))  # fmt: skip
        self.bulge = self._bulge_cones()

    def program(self, task: Task) -> ConeProgram:
        """The subproblem of ``task``: base rows, soft keep-outs, trust region.

        Variables: the vehicle's (r, u, sigma), then, with keep-out rows,
        the bulges ``beta`` (N) and one slack per keep-out interval. Rows:
        zero cone; nonnegative (base, keep-outs, trust region, slack
        signs); second-order cones (base, then the bulges').
        """
        rows, n_slack = task.rows, task.rows.groups
        n = self.mission.steps
        n_beta = n if rows.size else 0
        width = self.width + n_beta + n_slack
        parts: list[tuple[str, Cone, _Part]] = [
            ("base_zero", Cone.ZERO, self.zero),
            ("base_nonneg", Cone.NONNEG, self.nonneg),
        ]
        if rows.size:
            parts.append(("keepout", Cone.NONNEG, self._keepout(rows)))
        if math.isfinite(task.radius_m):
            ref = task.reference[1:-1].ravel()
            b = np.concatenate([ref + task.radius_m, task.radius_m - ref])
            parts.append(("trust_region", Cone.NONNEG, (*self.trust, b)))
        if n_slack:
            k = np.arange(n_slack)
            sign = (k, self.width + n_beta + k, -np.ones(n_slack), np.zeros(n_slack))
            parts.append(("slack", Cone.NONNEG, sign))
        parts.append(("base_soc", Cone.SOC, self.soc))
        if rows.size:
            parts.append(("bulge", Cone.SOC, self.bulge))
        sizes = [len(p[3]) for _, _, p in parts]
        starts = np.cumsum([0] + sizes)
        r = np.concatenate(
            [p[0] + s for (_, _, p), s in zip(parts, starts, strict=False)]
        )
        a = sp.coo_matrix(
            (np.concatenate([p[2] for _, _, p in parts]),
             (r, np.concatenate([p[1] for _, _, p in parts]))),
            shape=(int(starts[-1]), width),
        ).tocsc()  # fmt: skip
        spans = tuple(
            BlockSpan(name, cone, int(starts[i]), int(starts[i + 1]),
                      np.zeros(0, int), name, 4 if cone is Cone.SOC else 0)
            for i, (name, cone, _) in enumerate(parts)
        )  # fmt: skip
        q = np.zeros(width)
        q[: self.width] = self.q
        q[width - n_slack :] = task.slack_weight
        return ConeProgram(
            P=None, q=q, A=a, b=np.concatenate([p[3] for _, _, p in parts]),
            n_zero=self.sizes[0],
            n_nonneg=sum(sz for (_, c, _), sz in zip(parts, sizes, strict=True)
                         if c is Cone.NONNEG),
            soc_dims=self.soc_dims + (4,) * n_beta, spans=spans,
        )  # fmt: skip

    def _bulge_cones(self) -> _Part:
        """``beta_j >= |u_j + g| dt^2 / 8``, one SOC(4) per interval j.

        Columns of beta follow the vehicle's. Cone j: ``s0 = beta_j``,
        ``s1..3 = dt^2 / 8 (u_j + g)``.
        """
        m = self.mission
        n, h = m.steps, m.dt**2 / 8
        j = np.arange(n)
        rows = np.concatenate([4 * j, (4 * j[:, None] + 1 + np.arange(3)).ravel()])
        u0 = Layout(n).u0
        cols = np.concatenate(
            [self.width + j, (u0 + 3 * j[:, None] + np.arange(3)).ravel()]
        )
        vals = np.concatenate([-np.ones(n), np.full(3 * n, -h)])
        b = np.zeros((n, 4))
        b[:, 1:] = h * m.gravity
        return rows, cols, vals, b.ravel()

    def _keepout(self, rows: Rows) -> _Part:
        """``-normal . r[node] + beta[interval] - slack[group] <= -offset``."""
        k = np.arange(rows.size)
        n = self.mission.steps
        r_cols = 3 * rows.node[:, None] + np.arange(3)[None, :]
        return (
            np.concatenate([np.repeat(k, 3), k, k]),
            np.concatenate([r_cols.ravel(), self.width + rows.interval,
                            self.width + n + rows.group]),
            np.concatenate([-rows.normal.ravel(), np.ones(rows.size),
                            -np.ones(rows.size)]),
            -rows.offset,
        )  # fmt: skip


class Workspace:
    """The missions of a swarm and each vehicle's `VehicleProgram`, built once."""

    def __init__(self, missions: tuple[Mission, ...]) -> None:
        self.missions = missions
        self.programs: dict[int, VehicleProgram] = {}

    def vehicle(self, i: int) -> VehicleProgram:
        """Vehicle ``i``'s program (built on first use, then reused)."""
        if i not in self.programs:
            self.programs[i] = VehicleProgram(self.missions[i])
        return self.programs[i]

    def solve(self, task: Task, settings: ClarabelSettings) -> Outcome:
        """Solve one task (infeasibility is an outcome, not an error)."""
        t0 = time.perf_counter()
        vp = self.vehicle(task.vehicle)
        sol = solve_clarabel(vp.program(task), settings)
        steps = vp.mission.steps
        if not sol.status.feasible:
            nan = np.full
            return Outcome(
                task.vehicle, False, nan((steps + 1, 3), np.nan),
                nan((steps, 3), np.nan), nan(steps, np.nan), math.nan, math.nan,
                sol.iterations, time.perf_counter() - t0,
            )  # fmt: skip
        r, u, sigma = Layout(steps).split(sol.z[: vp.width])
        slacks = sol.z[len(sol.z) - task.rows.groups :] if task.rows.size else []
        slack = float(np.sum(np.maximum(slacks, 0.0)))
        fuel = float(vp.mission.dt * np.sum(sigma))
        return Outcome(
            task.vehicle, True, r.copy(), u.copy(), sigma.copy(), slack,
            fuel + task.slack_weight * slack, sol.iterations,
            time.perf_counter() - t0,
        )  # fmt: skip


SETTINGS = ClarabelSettings()
"""The solver settings of every subproblem (the planner's defaults)."""

_WORKER: Workspace | None = None
"""The workspace of this worker process (`init_worker`)."""


def init_worker(missions: tuple[Mission, ...]) -> None:
    """Set up a worker process's workspace once per plan (executor initializer)."""
    global _WORKER
    _WORKER = Workspace(missions)


def solve_tasks(tasks: list[Task], workspace: Workspace | None = None) -> list[Outcome]:
    """Solve a batch of tasks (in a worker: against its own workspace)."""
    ws = workspace if workspace is not None else _WORKER
    if ws is None:
        raise RuntimeError("solve_tasks: the worker has no workspace (init_worker)")
    return [ws.solve(t, SETTINGS) for t in tasks]


_CLUSTER: list[tuple[tuple[Mission, ...], Workspace]] = []
"""The workspace of the missions a cluster worker was last sent (one entry)."""


def solve_in_cluster(missions: tuple[Mission, ...], tasks: list[Task]) -> list[Outcome]:
    """`solve_tasks` on a cluster worker: the workspace kept while the missions are."""
    if not _CLUSTER or _CLUSTER[0][0] is not missions:
        _CLUSTER[:] = [(missions, Workspace(missions))]
    return solve_tasks(tasks, _CLUSTER[0][1])
