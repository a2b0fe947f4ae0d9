"""Partial condensing: the positions inside blocks of nodes eliminated by the dynamics.

The SOCP keeps a position for every node, tied by the second differences
(`formulation.dynamics_blocks`): row ``k`` of "dynamics" fixes ``r_k+2``
from ``r_k+1``, ``r_k`` and the inputs. In blocks of ``K`` nodes, the first
two positions of a block are kept and the others are eliminated through the
rows that fix them: ``r_e = H (b_e - D_k z_k)`` with ``H`` the inverse of
the rows' (constant, block lower-triangular) entries on ``r_e``. Every
other row then reads ``A_c z_k + s = b_c`` with ``A_c = R_k - G D_k``,
``b_c = b_R - G b_e``, ``G = R_e H``: fewer variables and rows, the same
optimum, and a row that bounded an eliminated position now involves at most
one block's inputs. The inputs of different axes stay apart (the dynamics
are per axis), so the rows stay sparse.

With few position rows (a screened program, `screening`) the condensed
program's KKT system is smaller and Clarabel takes a quarter to a third
less time (`tools/bench_planner.py`); with every room row (a first solve of
a shape) a row per node per bound turns into a row on a block's inputs and
condensing loses. So `condensed_solve` condenses a structure in blocks of
`BLOCK_NODES` only when that shrinks the program by `WORTH`, estimated from
the counts before anything is built and checked on the build.

Every program of a structure is condensed in the time units of the one it
was built for: with ``r = h / h0`` (``h = dt^2/2`` now and at the build),
the input columns (``u``, ``sigma``) are divided by ``r`` (``z = D z'``) and
the rows on inputs only (thrust bounds, pointing, the cones) multiplied by
it, so that a new tf changes only ``b`` and ``q``, never ``A`` (the
dynamics' ``-h`` on ``u`` stays ``-h0``). A kept Clarabel solver scales
every update with the equilibration of its first program: with ``dt`` in
``A``, condensed programs (entries up to ``K^2 h``) came back with equality
residuals ten times a fresh solve's. (Units of ``h`` itself, ``r = h``,
make the cones' residuals ``1/h`` times larger: worse.)

The map is linear in the data that changes between solves and is kept per
structure in the solver slots: ``A_c.data = S A'.data``, ``b_c = S_b b'``.
The entries it was built from (``R_e`` and the eliminated block) are
checked to be unchanged on every use. Solutions come back on the full
program: ``z_e`` from the kept variables, the eliminated rows' duals from
stationarity on ``z_e`` (``y_e = -H'(q_e + R_e' y)``), which also turns an
infeasibility certificate of the condensed program into one of the full
program. An answer whose equalities are off by more than `VELOCITY_TOL`
``dt`` is solved again by a new solver. A condensed solve that stops
without an answer (Clarabel's ``InsufficientProgress`` or ``NumericalError``
on condensed programs of tf probes just below the minimum, where the
program as it is gives ``PrimalInfeasible``) is solved as it is, and so is
every later program of that structure (a tf search's infeasible probes would
each pay a failed condensed solve first).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from offboard.planning.errors import SolverFailed
from offboard.planning.program import (
    ConeProgram,
    entry_columns,
    same_pattern,
    spans_without,
)
from offboard.planning.solution import ConeSolution

BLOCK_NODES = 16
"""Block length K (nodes). Measured on the thesis missions' screened programs,
N = 50 and 200, against the uncondensed solve: K = 12 to 25 about equal
(0.66-0.80 of the time), K = 8 0.74-0.85, K = 3 0.9-1.0."""
WORTH = 0.9
"""Condense when the condensed program's size (entries of ``A`` plus variables)
is at most this share of the original's."""
VELOCITY_TOL = 1e-7
"""Largest equality residual a condensed answer may have, over ``dt`` (m/s):
a dynamics row's residual over ``dt`` is the plan's velocity inconsistency.
A solver kept across missions and tf values scales new data with its first
program's equilibration; on condensed programs that left 5-10x a fresh
solve's residual now and then (5e-7 m/s where a fresh solve gives 5e-8).
Such an answer of a kept solver is solved again by a new solver, which is
kept instead; a new solver's answer stands (near tf_min every solver's is
less accurate)."""
_SLOT = "condensing"
"""The solver-slot key of a structure's `Condensing` (or None: not worth it)."""

Solve = Callable[[ConeProgram, dict], ConeSolution]
"""``(program, solver slots) -> solution``: the backend's solve."""


@dataclass(frozen=True)
class Elimination:
    """What to eliminate from a program, from its formulation.

    Attributes:
        rows: the equality rows that fix the eliminated variables, one each.
        cols: the eliminated variables (their block on ``rows`` invertible).
        inputs: (n,) bool, the columns in units of ``h`` in the time-scaled
            program (``u`` and ``sigma``).
        spread: per eliminated column, how many kept variables it is a
            combination of (for the size estimate before a build).
    """

    rows: np.ndarray
    cols: np.ndarray
    inputs: np.ndarray
    spread: np.ndarray


Eliminate = Callable[[ConeProgram, int], Elimination | None]
"""``(program, K) -> Elimination`` for blocks of K nodes, or None (nothing to
eliminate): the formulation's choice (`formulation.condensing_elimination`)."""


@dataclass(frozen=True)
class _Scaled:
    """One program's data in time-scaled units: ``z = d z'``, rows times ``e``."""

    a_data: np.ndarray
    b: np.ndarray
    q: np.ndarray
    d: np.ndarray
    e: np.ndarray


@dataclass(frozen=True)
class _Part:
    """The entries of ``A`` in one block of rows and columns, in block-local numbers.

    ``ids``: each entry's index into ``A.data``.
    """

    rows: np.ndarray
    cols: np.ndarray
    ids: np.ndarray
    shape: tuple[int, int]

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """The block as CSR, its entries taken from ``data`` (an ``A.data``)."""
        return sp.csr_matrix((data[self.ids], (self.rows, self.cols)), self.shape)


def _parts(
    A: sp.csc_matrix, row_groups: list[np.ndarray], col_groups: list[np.ndarray]
) -> list[list[_Part]]:
    """``A``'s entries split by groups of rows and of columns (each a partition).

    ``parts[i][j]``: rows ``row_groups[i]`` (in that order) x columns
    ``col_groups[j]``. One pass over the entries, no fancy indexing.
    """
    m, n = A.shape
    row_of, row_pos = np.empty(m, np.int64), np.empty(m, np.int64)
    for g, rows in enumerate(row_groups):
        row_of[rows], row_pos[rows] = g, np.arange(len(rows))
    col_of, col_pos = np.empty(n, np.int64), np.empty(n, np.int64)
    for g, cols in enumerate(col_groups):
        col_of[cols], col_pos[cols] = g, np.arange(len(cols))
    r = A.indices
    c = entry_columns(A)
    group = row_of[r] * len(col_groups) + col_of[c]
    out = []
    for i, rows in enumerate(row_groups):
        line = []
        for j, cols in enumerate(col_groups):
            ids = np.flatnonzero(group == i * len(col_groups) + j)
            line.append(_Part(row_pos[r[ids]], col_pos[c[ids]], ids,
                              (len(rows), len(cols))))  # fmt: skip
        out.append(line)
    return out


def _expand_columns(
    g: sp.csc_matrix, cols: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``cols``, every entry of that column of ``g``: (source, entry)."""
    lens = g.indptr[cols + 1] - g.indptr[cols]
    source = np.repeat(np.arange(len(cols)), lens)
    first = np.repeat(g.indptr[cols] - np.cumsum(lens) + lens, lens)
    return source, first + np.arange(lens.sum())


_INVERSES: OrderedDict[bytes, sp.csr_matrix] = OrderedDict()
"""Recent pivot-block inverses by content: one mission shape's structures (a
screen growing its rows, the tf probes' shapes) share their pivot block."""
_INVERSES_KEPT = 16
_INVERSES_LOCK = threading.Lock()


def _inverse_of(M: sp.csr_matrix) -> sp.csr_matrix:
    """`_block_inverse` of ``M``, the last `_INVERSES_KEPT` distinct ones kept."""
    M.sort_indices()
    key = b"".join(
        (np.asarray(M.shape).tobytes(), M.indptr.tobytes(), M.indices.tobytes(),
         M.data.tobytes())
    )  # fmt: skip
    with _INVERSES_LOCK:
        found = _INVERSES.get(key)
        if found is not None:
            _INVERSES.move_to_end(key)
            return found
    H = _block_inverse(M)
    with _INVERSES_LOCK:
        _INVERSES[key] = H
        while len(_INVERSES) > _INVERSES_KEPT:
            _INVERSES.popitem(last=False)
    return H


def _block_inverse(M: sp.csr_matrix) -> sp.csr_matrix:
    """``M^-1`` for ``M`` block-diagonal up to a symmetric permutation.

    The blocks are the connected components of ``M``'s pattern (with a
    nonzero diagonal, so row ``i`` and column ``i`` are one node); blocks of
    one size are inverted together (`numpy.linalg.inv` on a stack). For the
    dynamics' pivots, one block per axis and node block: K - 2 positions.
    """
    n = M.shape[0]
    count, label = csgraph.connected_components(M, directed=False)
    order = np.argsort(label, kind="stable")
    sizes = np.bincount(label, minlength=count)
    start = np.concatenate([[0], np.cumsum(sizes)])
    pos = np.empty(n, np.int64)
    pos[order] = np.arange(n) - start[label[order]]
    coo = M.tocoo()
    rows, cols, vals = [], [], []
    for size in np.unique(sizes):
        comps = np.flatnonzero(sizes == size)
        slot = np.full(count, -1)
        slot[comps] = np.arange(len(comps))
        mine = slot[label[coo.row]] >= 0
        stack = np.zeros((len(comps), size, size))
        stack[slot[label[coo.row[mine]]], pos[coo.row[mine]], pos[coo.col[mine]]] = (
            coo.data[mine]
        )
        inv = np.linalg.inv(stack)  # inv[c, a, b]: column member a, row member b
        members = order[start[comps][:, None] + np.arange(size)]
        rows.append(np.broadcast_to(members[:, :, None], inv.shape).ravel())
        cols.append(np.broadcast_to(members[:, None, :], inv.shape).ravel())
        vals.append(inv.ravel())
    r, c, v = (np.concatenate(x) for x in (rows, cols, vals))
    nz = v != 0
    return sp.csr_matrix((v[nz], (r[nz], c[nz])), shape=(n, n))


@dataclass
class Condensing:
    """One program structure's elimination, and the solvers of its condensed form.

    Attributes:
        kept_col, elim_col: variables kept / eliminated (sorted).
        kept_row, pivot_row: rows kept / used to eliminate.
        input_col, input_row: the columns in units of ``h`` and the rows on
            those columns only (divided by ``h``).
        power: per entry of ``A``, the power of ``h / h0`` it is multiplied by.
        h0: the ``dt^2/2`` the map was built for, s^2.
        fixed_ids, fixed_vals: ``A.data`` entries the map was built from
            (the eliminated block and ``R_e``) and their values.
        S: (nnz of ``A_c``, nnz of ``A``), ``A_c.data = S @ A'.data``.
        Sb: (kept rows, rows), ``b_c = Sb @ b'``.
        H: inverse of the eliminated block (eliminated columns x pivot rows).
        Gt: ``(R_e H)'`` (pivot rows x kept rows), for the pivot rows' duals.
        dk_ids, dk: ``D_k``'s entries in ``A.data`` and its CSR structure.
        program0: the condensed structure (its data the build's).
        solvers: solver slots of the condensed structure.
    """

    kept_col: np.ndarray
    elim_col: np.ndarray
    kept_row: np.ndarray
    pivot_row: np.ndarray
    input_col: np.ndarray
    input_row: np.ndarray
    power: np.ndarray
    h0: float
    fixed_ids: np.ndarray
    fixed_vals: np.ndarray
    S: sp.csr_matrix
    Sb: sp.csr_matrix
    H: sp.csr_matrix
    Gt: sp.csr_matrix
    dk_ids: np.ndarray
    dk: sp.csr_matrix
    program0: ConeProgram
    solvers: dict[object, object] = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Entries of the condensed ``A`` plus its variables."""
        return self.program0.A.nnz + self.program0.shape[1]

    def valid_for(self, p: ConeProgram) -> bool:
        """True when ``p`` has the entries this map was built from."""
        return bool(np.array_equal(p.A.data[self.fixed_ids], self.fixed_vals))

    def scaled(self, p: ConeProgram, h: float) -> _Scaled:
        """``p``'s data in the build's time units, for ``h = dt^2/2`` (s^2)."""
        ratio = h / self.h0
        d = np.where(self.input_col, 1.0 / ratio, 1.0)
        e = np.where(self.input_row, ratio, 1.0)
        return _Scaled(p.A.data * ratio**self.power, p.b * e, p.q * d, d, e)

    def _dk(self, x: _Scaled) -> sp.csr_matrix:
        """``D_k`` (pivot rows on the kept variables), time-scaled."""
        return same_pattern(self.dk, x.a_data[self.dk_ids])

    def _cost_shift(self, x: _Scaled) -> np.ndarray | None:
        """``H' q_e`` (None when the eliminated variables cost nothing)."""
        q_e = x.q[self.elim_col]
        return self.H.T @ q_e if np.any(q_e) else None

    def program(self, x: _Scaled) -> ConeProgram:
        """The condensed program of the time-scaled data ``x``."""
        c0 = self.program0
        A = same_pattern(c0.A, self.S @ x.a_data)
        q = x.q[self.kept_col]
        w = self._cost_shift(x)
        if w is not None:
            q = q - self._dk(x).T @ w
        return replace(c0, q=q, A=A, b=self.Sb @ x.b)

    def expand(self, x: _Scaled, sol: ConeSolution) -> ConeSolution:
        """``sol`` of the condensed program as a solution of the original one."""
        z = np.empty(len(x.q))
        z[self.kept_col] = sol.z[: len(self.kept_col)]
        b_e = x.b[self.pivot_row]
        z[self.elim_col] = self.H @ (b_e - self._dk(x) @ z[self.kept_col])
        w = self._cost_shift(x)
        objective = sol.objective + (0.0 if w is None else float(w @ b_e))
        dual = sol.dual
        if dual.size == len(self.kept_row):
            dual = np.empty(len(x.b))
            dual[self.kept_row] = sol.dual
            y_e = -(self.Gt @ sol.dual)
            feasible = sol.status.feasible
            dual[self.pivot_row] = y_e if w is None or not feasible else y_e - w
            dual = dual * x.e
        return replace(sol, z=z * x.d, dual=dual, objective=objective)


def _input_rows(p: ConeProgram, inputs: np.ndarray) -> np.ndarray:
    """Rows of ``p`` whose entries are all on ``inputs`` columns."""
    cols = entry_columns(p.A)
    off = np.zeros(p.shape[0], bool)
    off[p.A.indices[~inputs[cols]]] = True
    return ~off


def build(p: ConeProgram, el: Elimination, h: float) -> Condensing:
    """The elimination ``el`` of ``p``, whose ``dt^2/2`` is ``h`` (s^2).

    The pivot rows must be equalities whose entries on the eliminated
    columns form an invertible block (`formulation.condensing_elimination`
    gives a lower-triangular one of constants).
    """
    m, n = p.shape
    pivot_row, elim_col = el.rows, el.cols
    kept_row = np.setdiff1d(np.arange(m), pivot_row)
    kept_col = np.setdiff1d(np.arange(n), elim_col)
    input_row = _input_rows(p, el.inputs)
    cols = entry_columns(p.A)
    power = input_row[p.A.indices].astype(np.int8) - el.inputs[cols].astype(np.int8)
    data = p.A.data  # the build's own time units: ratio 1
    (De, Dk), (Re, Rk) = _parts(p.A, [pivot_row, kept_row], [elim_col, kept_col])
    H = _inverse_of(De.matrix(data))
    G = (Re.matrix(data) @ H).tocsc()
    G.sort_indices()
    # A_c = Rk - G Dk entry by entry: Rk's entries one to one, each Dk entry
    # (r, j) spread over -G[:, r] in column j; its pattern is every target
    mc = len(kept_row)
    src, entry = _expand_columns(G, Dk.rows)
    target = np.concatenate(
        [Rk.cols * mc + Rk.rows, Dk.cols[src] * mc + G.indices[entry]]
    )
    keys, slot = np.unique(target, return_inverse=True)
    source = np.concatenate([Rk.ids, Dk.ids[src]])
    weight = np.concatenate([np.ones(len(Rk.ids)), -G.data[entry]])
    S = sp.csr_matrix((weight, (slot, source)), shape=(len(keys), p.A.nnz))
    indptr = np.zeros(len(kept_col) + 1, np.int64)
    np.cumsum(np.bincount(keys // mc, minlength=len(kept_col)), out=indptr[1:])
    pattern = sp.csc_matrix(
        (np.ones(len(keys)), keys % mc, indptr), shape=(mc, len(kept_col))
    )
    Gc = G.tocoo()
    Sb = sp.csr_matrix(
        (np.concatenate([np.ones(mc), -Gc.data]),
         (np.concatenate([np.arange(mc), Gc.row]),
          np.concatenate([kept_row, pivot_row[Gc.col]]))),
        shape=(mc, m),
    )  # fmt: skip
    keep_row = np.ones(m, bool)
    keep_row[pivot_row] = False
    A0 = sp.csc_matrix((S @ data, pattern.indices, pattern.indptr), pattern.shape)
    program0 = ConeProgram(
        P=None, q=p.q[kept_col], A=A0, b=Sb @ p.b,
        n_zero=p.n_zero - len(pivot_row), n_nonneg=p.n_nonneg,
        soc_dims=p.soc_dims, spans=spans_without(p.spans, keep_row),
    )  # fmt: skip
    fixed = np.concatenate([De.ids, Re.ids])
    # D_k as CSR whose data are its entries' ids into A.data (for `_dk`)
    Dk_csr = sp.csr_matrix((Dk.ids + 1.0, (Dk.rows, Dk.cols)), Dk.shape)
    return Condensing(
        kept_col=kept_col, elim_col=elim_col, kept_row=kept_row, pivot_row=pivot_row,
        input_col=el.inputs, input_row=input_row, power=power, h0=h, fixed_ids=fixed,
        fixed_vals=p.A.data[fixed].copy(), S=S, Sb=Sb, H=H, Gt=G.T.tocsr(),
        dk_ids=Dk_csr.data.astype(np.int64) - 1, dk=Dk_csr, program0=program0,
    )  # fmt: skip


def _estimated_size(p: ConeProgram, el: Elimination) -> int:
    """An upper bound of the condensed size (entries of ``A`` plus variables).

    Every entry of a kept row on an eliminated column turns into
    ``el.spread`` entries; the pivot rows and the eliminated columns go.
    """
    pivot = np.zeros(p.shape[0], bool)
    pivot[el.rows] = True
    spread = np.zeros(p.shape[1], np.int64)
    spread[el.cols] = el.spread
    cols = entry_columns(p.A)
    kept = ~pivot[p.A.indices]
    grow = spread[cols[kept]]
    return int(np.sum(np.where(grow > 0, grow, 1))) + p.shape[1] - len(el.cols)


def choose(p: ConeProgram, eliminate: Eliminate, h: float) -> Condensing | None:
    """The condensing of ``p`` in blocks of `BLOCK_NODES`, if it is worth it."""
    if p.P is not None:
        return None
    el = eliminate(p, BLOCK_NODES)
    limit = WORTH * (p.A.nnz + p.shape[1])
    if el is None or not len(el.rows) or _estimated_size(p, el) > limit:
        return None
    c = build(p, el, h)
    return c if c.size <= limit else None


def condensed_solve(
    p: ConeProgram, slots: dict, eliminate: Eliminate, h: float, solve: Solve
) -> ConeSolution:
    """Solve ``p`` condensed when that is worth it for its structure, else as it is.

    ``slots``: the solver slots of ``p``'s structure (the condensing is kept
    there, its condensed solvers inside it); ``h``: the mission's
    ``dt^2/2``, s^2; ``solve(program, slots)``: the backend's solve.
    """
    if _SLOT not in slots:
        slots[_SLOT] = choose(p, eliminate, h)
    c = slots[_SLOT]
    if c is not None and not c.valid_for(p):
        c = slots[_SLOT] = choose(p, eliminate, h)
    if c is None:
        return solve(p, slots)
    x = c.scaled(p, h)
    condensed = c.program(x)
    fresh = not c.solvers  # a new solver: nothing better to ask
    try:
        sol = c.expand(x, solve(condensed, c.solvers))
    except SolverFailed:  # as it is from now on, on the structure's own solver
        slots[_SLOT] = None
        return solve(p, slots)
    tol = VELOCITY_TOL * (2 * h) ** 0.5
    if not fresh and sol.status.feasible and _equality_residual(p, sol.z) > tol:
        c.solvers = {}
        again = c.expand(x, solve(condensed, c.solvers))
        sol = replace(again, solve_s=again.solve_s + sol.solve_s)
    return sol


def _equality_residual(p: ConeProgram, z: np.ndarray) -> float:
    """Largest ``|b - A z|`` over ``p``'s equality rows (zero cone), in their units."""
    if not p.n_zero:
        return 0.0
    r = p.b - p.A @ z
    return float(np.max(np.abs(r[: p.n_zero])))
