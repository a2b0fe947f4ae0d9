"""`plan(mission) -> Plan`: the planner's one entry point, a dispatcher.

A mission with keep-out obstacles is non-convex and is planned by
sequential convex programming (`nonconvex.scp`); any other mission is
planned directly (`convex`): formulate, solve, check, and search tf, the
program's structure kept per mission shape (`parametric`, docs/planner.md).
"""

from __future__ import annotations

import numpy as np

from offboard.mission.model import Mission
from offboard.planning import convex
from offboard.planning.nonconvex import scp
from offboard.planning.plan import Plan
from offboard.planning.settings import DEFAULT_SETTINGS, PlannerSettings


def plan(
    mission: Mission,
    settings: PlannerSettings = DEFAULT_SETTINGS,
    warm_start: np.ndarray | None = None,
    diagnose: bool = True,
) -> Plan:
    """Plan ``mission``: minimum fuel at its tf, or after the tf search it asks for.

    Args:
        mission: the problem.
        settings: backend and solver settings.
        warm_start: initial guess z for the QP backend (fixed tf only), in
            the QP's layout (`Layout` without sigma: positions, then u).
        diagnose: find out why an infeasible mission is infeasible (extra
            solves); False raises at once with an undiagnosed `Diagnosis`
            (in-flight replanning cannot wait for a diagnosis).

    Raises:
        InfeasibleMission: no plan exists; ``.diagnosis`` says why.
        SolverFailed: the solver stopped without an answer; for the SOCP
            backends a `trouble.NumericalTrouble` (also on the data rescaled
            to unit order), whose message names the data's conditioning.
    """
    if mission.obstacles:  # keep-outs are non-convex: sequential convex programming
        return scp.plan(mission, settings)
    return convex.plan(mission, settings, warm_start, diagnose)
