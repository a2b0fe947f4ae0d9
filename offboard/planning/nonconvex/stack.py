"""The stacked SOCP of one SCP iteration and the keep-out violation it models.

`StackedProgram` puts the lossless-convex SOCPs of M vehicles (the blocks
of `build_program`, one copy per vehicle) side by side and adds, per SCP
iteration, the linearised keep-outs as soft half-spaces ("keepout",
"separation", one slack per interval), a per-axis trust region and the
slacks' sign rows. `keepout_halfspaces` makes those half-spaces about the
reference trajectories; `violation` is the true non-convex quantity they
linearise, the merit's penalty term (`offboard.planning.nonconvex.scp`).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from offboard.mission.model import Mission
from offboard.planning.formulation import (
    Layout,
    build_program,
    velocities_from_positions,
)
from offboard.planning.nonconvex.keepout import (
    Halfspaces,
    Trajectory,
    chord_clearances,
    obstacle_rows,
    pair_chord_distances,
    pair_rows,
)
from offboard.planning.program import BlockSpan, Cone, ConeProgram


class StackedProgram:
    """The SOCPs of M vehicles side by side, ready for extra rows.

    Rows are reordered so all zero-cone rows come first, then the
    nonnegative rows (the extra half-spaces and trust region at their
    end), then the second-order cones, as Clarabel wants.

    Attributes:
        missions: the vehicles, on one time grid.
        programs: each vehicle's `build_program`.
        width: variables of one vehicle's program.
        offsets: first column of each vehicle.
        q: the stacked linear cost (without slacks).
        sections: stacked (A, b) of the "zero", "nonneg" and "soc" rows.
        soc_dims: sizes of the stacked second-order cones.
    """

    def __init__(self, missions: list[Mission]) -> None:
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
        """(A, b) of ``n . (r_vehicle - r_other) >= offset``, one row per half-space.

        ``r_other`` is absent for an obstacle or a fixed vehicle.
        """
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

    def _trust_rows(
        self, refs: list[Trajectory], radius: float
    ) -> tuple[sp.csr_matrix, np.ndarray]:
        """(A, b) of ``|r_k - r_k,ref| <= radius`` (m) per axis, interior nodes."""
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
        refs: list[Trajectory],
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

        def pad(x: sp.csr_matrix, slack: sp.csr_matrix | None = None) -> sp.csr_matrix:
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
