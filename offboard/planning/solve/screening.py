"""Screened solves: bounds and tilt rows far from active left out, then checked.

The room and corridor bounds are a third of the SOCP's rows (294 of 806 at
N = 50) but few of them are ever active: a room is a safety margin and a
corridor binds at its edges. The tilt limit ("pointing") binds on a few
nodes of an aggressive plan and on none of most. A program without some
of these rows is a relaxation of the mission's program (the same
variables, fewer constraints), so:

- if the relaxation is infeasible, so is the mission (a certificate of the
  relaxation, padded with zeros on the rows left out, certifies the full
  program: ``A'y = 0``, ``b'y < 0``, ``y`` in the dual cone);
- if its optimum satisfies every row left out, it is feasible for the full
  program with the relaxation's optimal cost, which no feasible point of
  the full program beats: it is an optimum of the full program.

Every row left out is checked (``b - A z`` on it, one product), so the
answer is exact whatever rows are left out; which ones only decides the
speed. `Screen` keeps, per mission shape (in its `parametric.Workspace`),
the rows to keep: none known before the first solve of the shape (a
full solve); then every box row that came within `NEAR` of the plan's
extent of being active in any solve so far, and every pointing row within
`NEAR` of its terms' size (once one pointing row is missed, all of them:
the nodes where the tilt binds move with tf, and each miss costs a full
solve). A screened optimum that
violates a row left out is thrown away, the full program solved instead
(the kept full solver), and the rows it needs added; after `MAX_MISSES`
such misses a shape is no longer screened. The kept set only grows, so its
reduced structure (and the solver kept for it) is rebuilt a bounded number
of times.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from offboard.planning.program import (
    BlockSpan,
    Cone,
    ConeProgram,
    entry_columns,
    same_pattern,
    spans_without,
)
from offboard.planning.solution import ConeSolution

NEAR = 0.1
"""A box row is kept when its slack is below this share of the plan's extent
along its axis (m per m), a pointing row when below this share of its terms'
size: close enough to become active for a nearby start state or tf."""
OTHER_ROWS = ("pointing",)
"""Non-box rows screened too: the tilt limit is active on few nodes of most
plans (none on the thesis missions), and its rows are an eighth of a
condensed program's (Clarabel 0.84 -> 0.72 ms at N = 50, 4.18 -> 3.79 at 200)."""
MAX_MISSES = 3
"""Screened solves of one shape that may need a full solve before screening stops."""
_FEASIBILITY = 1e-8
"""Slack a row left out may lack, relative to ``1 + |b|`` (the solver's own
feasibility tolerance for the rows it has)."""

Solve = Callable[[ConeProgram, dict], ConeSolution]
"""``(program, solver slots) -> solution``: the backend's solve."""


def _is_box(span: BlockSpan) -> bool:
    """Room and corridor rows: single-variable position bounds (`box_block`)."""
    return span.cone is Cone.NONNEG and span.name.split("[")[0] in ("room", "corridor")


@dataclass
class _Reduced:
    """The structure of a program with some rows left out, and its solver slots."""

    keep_row: np.ndarray
    keep_entry: np.ndarray
    pattern: sp.csc_matrix
    spans: tuple[BlockSpan, ...]
    n_nonneg: int
    solvers: dict[object, object] = field(default_factory=dict)

    def program(self, p: ConeProgram) -> ConeProgram:
        """``p`` without the rows left out (its data, this structure)."""
        A = same_pattern(self.pattern, p.A.data[self.keep_entry])
        return ConeProgram(
            P=p.P, q=p.q, A=A, b=p.b[self.keep_row], n_zero=p.n_zero,
            n_nonneg=self.n_nonneg, soc_dims=p.soc_dims, spans=self.spans,
        )  # fmt: skip


def _reduce(p: ConeProgram, keep_row: np.ndarray) -> _Reduced:
    """The structure of ``p`` restricted to the rows ``keep_row``."""
    new_row = np.cumsum(keep_row) - 1
    keep_entry = keep_row[p.A.indices]
    n = p.shape[1]
    cols = entry_columns(p.A)
    counts = np.bincount(cols[keep_entry], minlength=n)
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(p.A.indptr.dtype)
    spans = spans_without(p.spans, keep_row)
    n_nonneg = sum(s.stop - s.start for s in spans if s.cone is Cone.NONNEG)
    indices = new_row[p.A.indices[keep_entry]].astype(p.A.indices.dtype)
    pattern = sp.csc_matrix(
        (p.A.data[keep_entry], indices, indptr), shape=(int(keep_row.sum()), n)
    )
    return _Reduced(keep_row, keep_entry, pattern, spans, n_nonneg)


@dataclass
class Screen:
    """The screened rows of one mission shape and which of them its solves keep.

    Attributes:
        rows: the screened rows (indices into the full program's rows): box
            rows first, then the pointing rows.
        col: the position variable each box row bounds (-1 for other rows).
        sign: +1 for an upper bound (``r <= b``), -1 for a lower one (0).
        positions: how many leading variables are positions (3 per node).
        pattern, entries: ``A`` on the screened rows (CSR) and where its
            entries are in ``A.data``.
        keep: which screened rows are kept; None before the first solve.
        misses: screened solves whose optimum needed a row left out.
        reduced: the structure without the rows not kept, once known.
    """

    rows: np.ndarray
    col: np.ndarray
    sign: np.ndarray
    positions: int
    pattern: sp.csr_matrix
    entries: np.ndarray
    keep: np.ndarray | None = None
    misses: int = 0
    reduced: _Reduced | None = None

    @classmethod
    def of(cls, p: ConeProgram, positions: int) -> Screen:
        """The screened rows of ``p``: box rows, then the pointing rows.

        A box row has one entry, +-1, on one of the positions.
        """
        spans = [s for s in p.spans if _is_box(s)] + [
            s for s in p.spans if s.name in OTHER_ROWS
        ]
        rows = np.concatenate([np.arange(s.start, s.stop) for s in spans] + [[]])
        rows = rows.astype(np.int64)
        col = np.full(p.shape[0], -1, np.int64)
        val = np.zeros(p.shape[0])
        cols = entry_columns(p.A)
        box = np.zeros(p.shape[0], bool)
        box[[r for s in spans if _is_box(s) for r in range(s.start, s.stop)]] = True
        hit = box[p.A.indices]
        col[p.A.indices[hit]] = cols[hit]
        val[p.A.indices[hit]] = p.A.data[hit]
        # A on the screened rows, as entries of A.data (their data changes)
        ids = sp.csc_matrix(
            (np.arange(1, p.A.nnz + 1, dtype=float), p.A.indices, p.A.indptr),
            shape=p.shape,
        ).tocsr()[rows]
        return cls(
            rows, col[rows], np.sign(val[rows]), positions,
            ids, ids.data.astype(np.int64) - 1,
        )  # fmt: skip

    def _rows(self, p: ConeProgram) -> sp.csr_matrix:
        """``A`` on the screened rows, with ``p``'s data."""
        return same_pattern(self.pattern, p.A.data[self.entries])

    def slack(self, p: ConeProgram, z: np.ndarray) -> np.ndarray:
        """``b - A z`` on the screened rows (m on box rows, m/s^2 on pointing)."""
        return p.b[self.rows] - self._rows(p) @ z

    def _threshold(self, p: ConeProgram, z: np.ndarray) -> np.ndarray:
        """Per screened row, the slack below which it counts as near active.

        Box rows: `NEAR` times the plan's extent along the row's axis (1 mm at
        least), m. Other rows: `NEAR` times the size of the row's terms
        (``|A| |z|``; for pointing ``~2 sigma cos(tilt)``), at least 1e-6.
        """
        r = z[: self.positions].reshape(-1, 3)
        extent = np.maximum(r.max(axis=0) - r.min(axis=0), 1e-3)
        terms = same_pattern(self.pattern, np.abs(p.A.data[self.entries])) @ np.abs(z)
        box = self.col >= 0
        return NEAR * np.where(box, extent[self.col % 3], np.maximum(terms, 1e-5))

    def _learn(
        self, p: ConeProgram, z: np.ndarray, also: np.ndarray | None = None
    ) -> None:
        """Keep the box rows near active at ``z`` (and ``also``); rebuild if grown."""
        grown = self.slack(p, z) <= self._threshold(p, z)
        if also is not None:
            grown |= also
        if self.keep is not None:
            grown |= self.keep
        if self.keep is None or np.any(grown != self.keep):
            self.keep = grown
            keep_row = np.ones(p.shape[0], bool)
            keep_row[self.rows[~grown]] = False
            self.reduced = _reduce(p, keep_row)

    def solve(self, p: ConeProgram, full_slots: dict, solve: Solve) -> ConeSolution:
        """An optimum (or infeasibility) of ``p``, through the screened program.

        ``full_slots``: the workspace's solver slots for the full program;
        ``solve(program, slots)``: the backend's solve.
        """
        red = self.reduced
        if red is None or self.misses >= MAX_MISSES or red.keep_row.all():
            sol = solve(p, full_slots)
            if sol.status.feasible and self.misses < MAX_MISSES:
                self._learn(p, sol.z)
            return sol
        sol = solve(red.program(p), red.solvers)
        if not sol.status.feasible:
            return replace(sol, dual=_padded(sol.dual, red.keep_row))
        slack = self.slack(p, sol.z)
        left_out = ~red.keep_row[self.rows]
        bad = left_out & (slack < -_FEASIBILITY * (1 + np.abs(p.b[self.rows])))
        if not np.any(bad):
            if np.any(left_out & (slack <= 0.5 * self._threshold(p, sol.z))):
                self._learn(p, sol.z)  # rows getting close join for next time
            return replace(sol, dual=_padded(sol.dual, red.keep_row))
        self.misses += 1
        full = solve(p, full_slots)
        if full.status.feasible:
            if np.any(bad & (self.col < 0)):  # the tilt binds: keep all its rows
                bad = bad | (self.col < 0)
            self._learn(p, full.z, also=bad)
        return replace(full, solve_s=full.solve_s + sol.solve_s)


def _padded(dual: np.ndarray, keep_row: np.ndarray) -> np.ndarray:
    """A reduced program's duals on the full program's rows (0 where left out)."""
    if dual.size != keep_row.sum():
        return dual
    out = np.zeros(keep_row.size)
    out[keep_row] = dual
    return out
