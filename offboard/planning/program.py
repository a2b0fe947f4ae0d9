"""A conic program in Clarabel's form, with every row block named.

``minimize 1/2 z'Pz + q'z  subject to  A z + s = b,  s in K``, where K is a
product of a zero cone (equalities), a nonnegative cone (``A z <= b``) and
second-order cones. Each block of rows carries a name (``dynamics``,
``waypoint[0]``, ``lcvx_norm``, ...), the node index of each row and the
group it belongs to, so residuals, certificates and diagnoses can say which
constraint they are about.
"""

from __future__ import annotations

import copy
import enum
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


class Cone(enum.Enum):
    """The cone a block's slack lives in."""

    ZERO = "zero"
    NONNEG = "nonneg"
    SOC = "soc"


@dataclass(frozen=True)
class Block:
    """Rows ``A[rows] z + s = b[rows]`` of one named constraint.

    Built from COO triplets with block-local row numbers; `assemble` places
    the blocks one after the other. ``node`` gives the time node of each
    row. ``group`` is what a diagnosis can drop together (e.g. ``final``
    for the final position and velocity rows); ``soc_dim`` is the size of
    each second-order cone for SOC blocks.
    """

    name: str
    cone: Cone
    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    b: np.ndarray
    node: np.ndarray
    group: str
    soc_dim: int = 0
    unit: np.ndarray | None = None
    coef: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Number of rows."""
        return len(self.b)

    @property
    def units(self) -> np.ndarray:
        """Each entry's value over its coefficient (``vals`` when there is none)."""
        return self.vals if self.unit is None else self.unit

    @property
    def coefs(self) -> np.ndarray:
        """Each entry's coefficient code (0: a constant entry, ``vals = units``)."""
        return np.zeros(len(self.vals), np.int64) if self.coef is None else self.coef


@dataclass(frozen=True)
class BlockSpan:
    """Where a block landed in the assembled program."""

    name: str
    cone: Cone
    start: int
    stop: int
    node: np.ndarray
    group: str
    soc_dim: int = 0

    @property
    def rows(self) -> slice:
        """Row slice of this block in ``A`` and ``b``."""
        return slice(self.start, self.stop)


@dataclass(frozen=True)
class ConeProgram:
    """The assembled program, ready for a conic solver.

    Attributes:
        P: upper-triangular CSC (n, n), or None for a linear objective.
        q: (n,) linear cost.
        A: CSC (m, n).
        b: (m,).
        n_zero, n_nonneg: sizes of the zero and nonnegative cones.
        soc_dims: sizes of the second-order cones, in row order.
        spans: the named blocks in row order.
    """

    P: sp.csc_matrix | None
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_zero: int
    n_nonneg: int
    soc_dims: tuple[int, ...]
    spans: tuple[BlockSpan, ...]

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, variables)."""
        return self.A.shape

    def span(self, name: str) -> BlockSpan:
        """The block called ``name``."""
        for s in self.spans:
            if s.name == name:
                return s
        raise KeyError(f"no constraint block named {name!r}")

    def residuals(self, z: np.ndarray) -> dict[str, float]:
        """Worst violation of each block at ``z`` (0 when satisfied).

        Equalities: max |b - Az|. Inequalities: max(0, -(b - Az)).
        SOC blocks: max over cones of ||s_bar|| - s_0, floored at 0.
        """
        s = self.b - self.A @ z
        out = {}
        for span in self.spans:
            part = s[span.rows]
            if part.size == 0:
                out[span.name] = 0.0
            elif span.cone is Cone.ZERO:
                out[span.name] = float(np.max(np.abs(part)))
            elif span.cone is Cone.NONNEG:
                out[span.name] = float(max(0.0, -np.min(part)))
            else:
                cones = part.reshape(-1, span.soc_dim)
                gap = np.linalg.norm(cones[:, 1:], axis=1) - cones[:, 0]
                out[span.name] = float(max(0.0, np.max(gap)))
        return out


Triplets = tuple[np.ndarray, np.ndarray, np.ndarray]
"""COO triplets (rows, cols, vals) of part of a block, rows block-local."""

ScaledTerm = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(rows, cols, vals, units, coefficient codes): entries ``vals = units * c``
for a data coefficient ``c`` that changes with the mission but not the
sparsity (``dt^2/2``, ``cos(tilt)``); see `scaled_term`."""


def term(rows: np.ndarray, cols: np.ndarray, val: float) -> Triplets:
    """Triplets with one coefficient ``val`` at every (``rows``, ``cols``) pair.

    Args:
        rows: block-local row of each entry.
        cols: variable (column of ``A``) of each entry.
        val: the coefficient of every entry (unit of the row over the unit
            of the variable).
    """
    return rows, cols, np.full(len(rows), val)


def scaled_term(
    rows: np.ndarray, cols: np.ndarray, unit: float, coef: int, value: float
) -> ScaledTerm:
    """Entries ``unit * value`` whose coefficient ``value`` is data (code ``coef``).

    A cached program (`offboard.planning.solve.parametric`) keeps the sparsity and
    recomputes these entries as ``unit * value`` for a new mission of the
    same shape; ``coef`` (>= 1) names the coefficient to its builder.
    """
    k = len(rows)
    return (rows, cols, np.full(k, unit * value), np.full(k, unit),
            np.full(k, coef, np.int64))  # fmt: skip


def block(
    name: str,
    cone: Cone,
    terms: list[Triplets | ScaledTerm],
    b: np.ndarray,
    node: np.ndarray,
    group: str,
    soc_dim: int = 0,
) -> Block:
    """A `Block` from ``terms``, the triplets concatenated.

    Args:
        name: the block's name (``dynamics``, ``waypoint[0]``, ...).
        cone: the cone of the block's slack.
        terms: triplets with block-local rows (`term` makes the simple ones,
            `scaled_term` those with a data coefficient).
        b: right-hand side, one entry per row, in the rows' units.
        node: the time node of each row.
        group: what a diagnosis drops together with this block.
        soc_dim: size of each second-order cone (SOC blocks only).
    """
    rows, cols, vals = (np.concatenate([t[i] for t in terms]) for i in range(3))
    unit = coef = None
    if any(len(t) == 5 for t in terms):
        unit = np.concatenate([t[3] if len(t) == 5 else t[2] for t in terms])
        coef = np.concatenate(
            [t[4] if len(t) == 5 else np.zeros(len(t[0]), np.int64) for t in terms]
        )
    return Block(
        name, cone, rows, cols, vals, np.asarray(b, float), node, group, soc_dim,
        unit, coef,
    )  # fmt: skip


_CONE_ORDER = (Cone.ZERO, Cone.NONNEG, Cone.SOC)


def _csc(
    rows: np.ndarray,
    cols: np.ndarray,
    vals: np.ndarray,
    shape: tuple[int, int],
    order: np.ndarray,
) -> sp.csc_matrix:
    """CSC from triplets without duplicates (the blocks never repeat an entry).

    ``order`` sorts the entries by (column, row): sorting directly is several
    times cheaper than scipy's general COO conversion (1-3 ms per plan).
    """
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=shape[1]), out=indptr[1:])
    return sp.csc_matrix((vals[order], rows[order], indptr), shape=shape)


@dataclass(frozen=True)
class Pattern:
    """How an assembled ``A`` is made from its blocks' entries.

    ``A.data == units * c[coefs]`` for the coefficient values ``c`` (``c[0]
    = 1``) the program was built with: a program of the same shape with new
    coefficients needs only this product, not a new sort.
    """

    units: np.ndarray
    coefs: np.ndarray


def assemble(
    blocks: list[Block], q: np.ndarray, P: sp.csc_matrix | None = None
) -> ConeProgram:
    """Stack blocks (zero, then nonnegative, then SOC) into one program."""
    return assemble_with_pattern(blocks, q, P)[0]


def ordered_blocks(blocks: list[Block]) -> list[Block]:
    """The non-empty blocks in row order: zero, then nonnegative, then SOC."""
    return [b for cone in _CONE_ORDER for b in blocks if b.cone is cone and b.size]


def assemble_with_pattern(
    blocks: list[Block], q: np.ndarray, P: sp.csc_matrix | None = None
) -> tuple[ConeProgram, Pattern]:
    """`assemble`, and the `Pattern` that rebuilds ``A.data`` from coefficients."""
    ordered = ordered_blocks(blocks)
    offsets = np.cumsum([0] + [b.size for b in ordered])
    rows = np.concatenate([b.rows + o for b, o in zip(ordered, offsets, strict=False)])
    cols = np.concatenate([b.cols for b in ordered])
    shape = (int(offsets[-1]), len(q))
    order = np.lexsort((rows, cols))
    A = _csc(rows, cols, np.concatenate([b.vals for b in ordered]), shape, order)
    pattern = Pattern(
        units=np.concatenate([b.units for b in ordered])[order],
        coefs=np.concatenate([b.coefs for b in ordered])[order],
    )
    spans = tuple(
        BlockSpan(b.name, b.cone, int(o), int(o + b.size), b.node, b.group, b.soc_dim)
        for b, o in zip(ordered, offsets, strict=False)
    )
    soc_dims: list[int] = []
    for b in ordered:
        if b.cone is Cone.SOC:
            soc_dims += [b.soc_dim] * (b.size // b.soc_dim)
    program = ConeProgram(
        P=P,
        q=q,
        A=A,
        b=np.concatenate([b.b for b in ordered]),
        n_zero=sum(b.size for b in ordered if b.cone is Cone.ZERO),
        n_nonneg=sum(b.size for b in ordered if b.cone is Cone.NONNEG),
        soc_dims=tuple(soc_dims),
        spans=spans,
    )
    return program, pattern


def spans_without(
    spans: tuple[BlockSpan, ...], keep_row: np.ndarray
) -> tuple[BlockSpan, ...]:
    """``spans`` of a program whose rows ``~keep_row`` are taken out, renumbered."""
    out, start = [], 0
    for s in spans:
        kept = keep_row[s.rows]
        stop = start + int(kept.sum())
        out.append(BlockSpan(s.name, s.cone, start, stop, s.node[kept], s.group,
                             s.soc_dim))  # fmt: skip
        start = stop
    return tuple(out)


def entry_columns(A: sp.csc_matrix) -> np.ndarray:
    """The column of each stored entry of ``A``, in ``A.data`` order."""
    return np.repeat(np.arange(A.shape[1]), np.diff(A.indptr))


def same_pattern(A: sp.spmatrix, data: np.ndarray) -> sp.spmatrix:
    """``A``'s sparsity with ``data`` as its entries, without scipy's format checks.

    A shallow copy (the index arrays shared) whose ``data`` is replaced:
    the structure was checked when ``A`` was made, and the constructor's
    checks cost 10 us a call, several times a plan (1.6 us this way).
    """
    out = copy.copy(A)
    out.data = data
    return out


def with_data(
    program: ConeProgram,
    pattern: Pattern,
    coefficients: np.ndarray,
    b: np.ndarray,
    q: np.ndarray,
) -> ConeProgram:
    """``program``'s shape with new data: ``A`` from ``pattern``, new ``b`` and ``q``.

    ``coefficients[c]`` is the value of coefficient code ``c`` (index 0 is
    1: the constant entries). Nothing is sorted or allocated beyond the
    three data arrays.
    """
    A = program.A
    data = pattern.units * coefficients[pattern.coefs]
    A_new = same_pattern(A, data)
    return ConeProgram(
        P=program.P,
        q=q,
        A=A_new,
        b=b,
        n_zero=program.n_zero,
        n_nonneg=program.n_nonneg,
        soc_dims=program.soc_dims,
        spans=program.spans,
    )
