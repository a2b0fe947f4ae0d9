"""Cached parametric programs: the sparsity once per mission shape, new data per solve.

The SOCP's sparsity depends only on the mission's *shape*
(`formulation.socp_shape`: the steps, the distinct waypoints and corridors
on their nodes, the finite bounds, the thrust-rate steps and the excluded
groups), never on its data (start state, tf, positions, bounds, thrust
limits). A replan from a new state, every tf of a bisection or golden
section and every diagnosis probe without the same group have programs
that differ only in ``b``, ``q`` and the two data coefficients of ``A``
(``dt^2/2`` and ``cos(tilt_max)``, `formulation.coefficients`).

`PROGRAMS` keeps, per shape, a `Workspace`: the assembled program with its
`program.Pattern` (so a new mission's ``A.data`` is one vector product, no
sort) and a slot for each backend's solver objects (Clarabel's
``DefaultSolver`` takes ``update(q, b, A)``; QOCO ``update_vector_data`` /
``update_matrix_data``), which then skip their allocation and symbolic
factorisation. Interior-point solvers take no warm start: the iterations
stay the same, only the per-solve setup goes. Its `screening.Screen`
leaves out the room and corridor rows that were far from active in the
shape's earlier solves, and checks them on the answer.

A workspace is checked out for one solve and returned after it, so two
threads never share one; a second thread with the same shape just builds
its own. The cache holds at most ``capacity`` workspaces (least recently
used dropped first).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from offboard.mission.model import Mission
from offboard.planning.formulation import (
    Layout,
    block_rhs,
    coefficients,
    socp_blocks,
    socp_cost,
    socp_shape,
)
from offboard.planning.program import (
    ConeProgram,
    Pattern,
    assemble_with_pattern,
    with_data,
)
from offboard.planning.solve.screening import Screen


@dataclass
class Workspace:
    """One mission shape: its assembled program and the solvers kept for it.

    Attributes:
        shape: `formulation.socp_shape` of the missions it serves.
        program: the program as first assembled (its sparsity and spans).
        pattern: how ``A.data`` follows from the data coefficients.
        solvers: backend name (and settings) -> that backend's solver state;
            owned by the backends (`offboard.planning.backends`).
        screen: which position-bound rows its solves leave out and check
            (`screening.Screen`).
        uses: solves served, the first (the build) included.
    """

    shape: tuple
    program: ConeProgram
    pattern: Pattern
    screen: Screen
    solvers: dict[object, object] = field(default_factory=dict)
    uses: int = 0

    def program_for(self, m: Mission) -> ConeProgram:
        """``m``'s program: this shape's sparsity with ``m``'s data."""
        b = np.concatenate([block_rhs(m, span.name) for span in self.program.spans])
        return with_data(self.program, self.pattern, coefficients(m), b, socp_cost(m))


def new_workspace(m: Mission, exclude: Iterable[str] = ()) -> Workspace:
    """Build ``m``'s program from its blocks and keep its structure."""
    program, pattern = assemble_with_pattern(socp_blocks(m, exclude), socp_cost(m))
    screen = Screen.of(program, Layout(m.steps).u0)
    return Workspace(socp_shape(m, exclude), program, pattern, screen)


class ProgramCache:
    """Workspaces by mission shape, least recently used dropped first."""

    def __init__(self, capacity: int = 64):
        self.capacity = capacity
        self._free: OrderedDict[tuple, list[Workspace]] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def _take(self, shape: tuple) -> Workspace | None:
        with self._lock:
            spare = self._free.get(shape)
            if not spare:
                self.misses += 1
                return None
            self.hits += 1
            ws = spare.pop()
            if not spare:
                del self._free[shape]
            return ws

    def _give(self, ws: Workspace) -> None:
        with self._lock:
            self._free.setdefault(ws.shape, []).append(ws)
            self._free.move_to_end(ws.shape)
            while sum(len(v) for v in self._free.values()) > self.capacity:
                oldest = next(iter(self._free))
                self._free[oldest].pop(0)
                if not self._free[oldest]:
                    del self._free[oldest]

    @contextmanager
    def checkout(
        self, m: Mission, exclude: Iterable[str] = ()
    ) -> Iterator[tuple[Workspace, ConeProgram]]:
        """(the workspace of ``m``'s shape, ``m``'s program), for one solve.

        The workspace returns to the cache afterwards (also after an error:
        a backend drops its own solver state when a solve fails).
        """
        shape = socp_shape(m, exclude)
        ws = self._take(shape)
        if ws is None:
            ws = new_workspace(m, exclude)
            program = ws.program
        else:
            program = ws.program_for(m)
        ws.uses += 1
        try:
            yield ws, program
        finally:
            self._give(ws)

    def clear(self) -> None:
        """Drop every workspace (and the solvers they hold)."""
        with self._lock:
            self._free.clear()

    @contextmanager
    def scratch(self) -> Iterator[None]:
        """An empty cache for the block, the workspaces before it back after.

        What a first plan of every shape costs, measured without dropping
        the structures other callers keep (`tools/bench_planner.py`).
        """
        with self._lock:
            kept, self._free = self._free, OrderedDict()
        try:
            yield
        finally:
            with self._lock:
                self._free = kept


PROGRAMS = ProgramCache()
"""The planner's one cache of SOCP workspaces (`convex` solves through it)."""
