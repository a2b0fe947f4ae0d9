"""`PlannerSettings`: how to plan (backend, solver settings, tf tolerance)."""

from __future__ import annotations

from dataclasses import dataclass, field

from offboard.planning.backends import BACKENDS, ClarabelSettings, QocoSettings


@dataclass(frozen=True)
class PlannerSettings:
    """How to plan; never part of the mission.

    Attributes:
        backend: "clarabel" (SOCP, minimum fuel), "qoco" (the same SOCP
            with QOCO, Clarabel proving infeasibility) or "qpsolvers" (QP,
            minimum energy, polyhedral thrust set); a key of `BACKENDS`.
        clarabel: Clarabel settings for the SOCP.
        qp_solver: qpsolvers' name of the QP solver.
        azimuth_facets, elevation_facets: size of the polyhedral thrust set.
        tf_tolerance: relative tolerance of the tf searches.
        qp_options: extra keyword settings for the QP solver, as (name,
            value) pairs (e.g. OSQP's ``eps_abs``, ``polish``, ``time_limit``).
        qoco: QOCO settings for the SOCP (backend "qoco").
        screen: leave out the room and corridor rows that were far from
            active in earlier solves of the mission's shape, and check them
            on the answer (`planning.solve.screening`: the same optimum, fewer
            rows); False solves every row every time.
    """

    backend: str = "clarabel"
    clarabel: ClarabelSettings = field(default_factory=ClarabelSettings)
    qp_solver: str = "clarabel"
    azimuth_facets: int = 8
    elevation_facets: int = 4
    tf_tolerance: float = 0.01
    qp_options: tuple[tuple[str, float | bool], ...] = ()
    qoco: QocoSettings = field(default_factory=QocoSettings)
    screen: bool = True

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(
                f"backend = {self.backend!r}: expected one of {', '.join(BACKENDS)}"
            )
        BACKENDS[self.backend].check(self)
        if not 0 < self.tf_tolerance < 1:
            raise ValueError(
                f"tf_tolerance = {self.tf_tolerance}: expected 0 < tolerance < 1"
            )


DEFAULT_SETTINGS = PlannerSettings()
"""The settings `plan` uses when given none (Clarabel, its defaults)."""
