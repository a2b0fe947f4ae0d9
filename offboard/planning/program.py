"""A conic program in Clarabel's form, with every row block named.

``minimize 1/2 z'Pz + q'z  subject to  A z + s = b,  s in K``, where K is a
product of a zero cone (equalities), a nonnegative cone (``A z <= b``) and
second-order cones. Each block of rows carries a name (``dynamics``,
``waypoint[0]``, ``lcvx_norm``, ...), the node index of each row and the
group it belongs to, so residuals, certificates and diagnoses can say which
constraint they are about.
"""

from __future__ import annotations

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

    @property
    def size(self) -> int:
        """Number of rows."""
        return len(self.b)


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


def term(rows: np.ndarray, cols: np.ndarray, val: float) -> Triplets:
    """Triplets with one coefficient ``val`` at every (``rows``, ``cols``) pair.

    Args:
        rows: block-local row of each entry.
        cols: variable (column of ``A``) of each entry.
        val: the coefficient of every entry (unit of the row over the unit
            of the variable).
    """
    return rows, cols, np.full(len(rows), val)


def block(
    name: str,
    cone: Cone,
    terms: list[Triplets],
    b: np.ndarray,
    node: np.ndarray,
    group: str,
    soc_dim: int = 0,
) -> Block:
    """A `Block` from ``terms``, the triplets concatenated.

    Args:
        name: the block's name (``dynamics``, ``waypoint[0]``, ...).
        cone: the cone of the block's slack.
        terms: triplets with block-local rows (`term` makes the simple ones).
        b: right-hand side, one entry per row, in the rows' units.
        node: the time node of each row.
        group: what a diagnosis drops together with this block.
        soc_dim: size of each second-order cone (SOC blocks only).
    """
    rows, cols, vals = (np.concatenate(x) for x in zip(*terms, strict=True))
    return Block(
        name, cone, rows, cols, vals, np.asarray(b, float), node, group, soc_dim
    )


_CONE_ORDER = (Cone.ZERO, Cone.NONNEG, Cone.SOC)


def _csc(
    rows: np.ndarray, cols: np.ndarray, vals: np.ndarray, shape: tuple[int, int]
) -> sp.csc_matrix:
    """CSC from triplets without duplicates (the blocks never repeat an entry).

    Sorting by (column, row) directly is several times cheaper than scipy's
    general COO conversion, which matters at 1-3 ms per plan.
    """
    order = np.lexsort((rows, cols))
    indptr = np.zeros(shape[1] + 1, dtype=np.int64)
    np.cumsum(np.bincount(cols, minlength=shape[1]), out=indptr[1:])
    return sp.csc_matrix((vals[order], rows[order], indptr), shape=shape)


def assemble(
    blocks: list[Block], q: np.ndarray, P: sp.csc_matrix | None = None
) -> ConeProgram:
    """Stack blocks (zero, then nonnegative, then SOC) into one program."""
    ordered = [b for cone in _CONE_ORDER for b in blocks if b.cone is cone and b.size]
    offsets = np.cumsum([0] + [b.size for b in ordered])
    rows = np.concatenate([b.rows + o for b, o in zip(ordered, offsets, strict=False)])
    A = _csc(
        rows,
        np.concatenate([b.cols for b in ordered]),
        np.concatenate([b.vals for b in ordered]),
        (int(offsets[-1]), len(q)),
    )
    spans = tuple(
        BlockSpan(b.name, b.cone, int(o), int(o + b.size), b.node, b.group, b.soc_dim)
        for b, o in zip(ordered, offsets, strict=False)
    )
    soc_dims: list[int] = []
    for b in ordered:
        if b.cone is Cone.SOC:
            soc_dims += [b.soc_dim] * (b.size // b.soc_dim)
    return ConeProgram(
        P=P,
        q=q,
        A=A,
        b=np.concatenate([b.b for b in ordered]),
        n_zero=sum(b.size for b in ordered if b.cone is Cone.ZERO),
        n_nonneg=sum(b.size for b in ordered if b.cone is Cone.NONNEG),
        soc_dims=tuple(soc_dims),
        spans=spans,
    )
