"""Screened solves: position bounds far from active left out, then checked.

The room and corridor bounds are a third of the SOCP's rows (294 of 806 at
N = 50) but few of them are ever active: a room is a safety margin and a
corridor binds at its edges. A program without some of these rows is a
relaxation of the mission's program (the same variables, fewer
constraints), so:

- if the relaxation is infeasible, so is the mission (a certificate of the
  relaxation, padded with zeros on the rows left out, certifies the full
  program: ``A'y = 0``, ``b'y < 0``, ``y`` in the dual cone);
- if its optimum satisfies every row left out, it is feasible for the full
  program with the relaxation's optimal cost, which no feasible point of
  the full program beats: it is an optimum of the full program.

Every row left out is checked (``b - A z`` on it, one gather), so the
answer is exact whatever rows are left out; which ones only decides the
speed. `Screen` keeps, per mission shape (in its `parametric.Workspace`),
the box rows to keep: none known before the first solve of the shape (a
full solve); then every box row that came within `NEAR` of the plan's
extent of being active in any solve so far. A screened optimum that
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
    same_pattern,
    spans_without,
)
from offboard.planning.solution import ConeSolution

NEAR = 0.1
"""A box row is kept when its slack is below this share of the plan's extent
along its axis (m per m): close enough to become active for a nearby start
state or tf."""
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
    cols = np.repeat(np.arange(n), np.diff(p.A.indptr))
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
    """The box rows of one mission shape and which of them its solves keep.

    Attributes:
        rows: the box rows (indices into the full program's rows).
        col: the position variable each bounds.
        sign: +1 for an upper bound (``r <= b``), -1 for a lower one.
        positions: how many leading variables are positions (3 per node).
        keep: which box rows are kept; None before the first solve.
        misses: screened solves whose optimum needed a row left out.
        reduced: the structure without the rows not kept, once known.
    """

    rows: np.ndarray
    col: np.ndarray
    sign: np.ndarray
    positions: int
    keep: np.ndarray | None = None
    misses: int = 0
    reduced: _Reduced | None = None

    @classmethod
    def of(cls, p: ConeProgram, positions: int) -> Screen:
        """The box rows of ``p`` (each one entry, +-1, on one of its positions)."""
        rows = np.concatenate(
            [np.arange(s.start, s.stop) for s in p.spans if _is_box(s)] + [[]]
        ).astype(np.int64)
        col = np.full(p.shape[0], -1, np.int64)
        val = np.zeros(p.shape[0])
        cols = np.repeat(np.arange(p.shape[1]), np.diff(p.A.indptr))
        box = np.zeros(p.shape[0], bool)
        box[rows] = True
        hit = box[p.A.indices]
        col[p.A.indices[hit]] = cols[hit]
        val[p.A.indices[hit]] = p.A.data[hit]
        return cls(rows, col[rows], np.sign(val[rows]), positions)

    def slack(self, p: ConeProgram, z: np.ndarray) -> np.ndarray:
        """``b - A z`` on the box rows, m."""
        return p.b[self.rows] - self.sign * z[self.col]

    def _threshold(self, z: np.ndarray) -> np.ndarray:
        """Per box row, the slack below which it counts as near active, m.

        `NEAR` times the plan's extent along the row's axis (1 mm at least).
        """
        r = z[: self.positions].reshape(-1, 3)
        extent = np.maximum(r.max(axis=0) - r.min(axis=0), 1e-3)
        return NEAR * extent[self.col % 3]

    def _learn(
        self, p: ConeProgram, z: np.ndarray, also: np.ndarray | None = None
    ) -> None:
        """Keep the box rows near active at ``z`` (and ``also``); rebuild if grown."""
        grown = self.slack(p, z) <= self._threshold(z)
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
            if np.any(left_out & (slack <= 0.5 * self._threshold(sol.z))):
                self._learn(p, sol.z)  # rows getting close join for next time
            return replace(sol, dual=_padded(sol.dual, red.keep_row))
        self.misses += 1
        full = solve(p, full_slots)
        if full.status.feasible:
            self._learn(p, full.z, also=bad)
        return replace(full, solve_s=full.solve_s + sol.solve_s)


def _padded(dual: np.ndarray, keep_row: np.ndarray) -> np.ndarray:
    """A reduced program's duals on the full program's rows (0 where left out)."""
    if dual.size != keep_row.sum():
        return dual
    out = np.zeros(keep_row.size)
    out[keep_row] = dual
    return out
