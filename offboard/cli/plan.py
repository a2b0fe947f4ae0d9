"""``offboard plan MISSION``: plan a mission file (or a swarm file) and print it.

Prints a summary, or one JSON object with ``--json``; a plan that takes
longer than ``--progress-after`` (1 s) says so on stderr
(`offboard.planning.progress`). Exit codes: 0
planned; 1 the mission is infeasible (the diagnosis is printed); 2 bad
input (mission file or arguments); 3 the solver failed.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys

from offboard.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INFEASIBLE,
    EXIT_OK,
    EXIT_SOLVER,
    print_error,
)
from offboard.mission.file import load_mission, shipped_missions
from offboard.mission.model import Mission, MissionError, TimeMode, check_tf_limit
from offboard.mission.swarm_file import is_swarm_file, load_swarm
from offboard.planning import (
    METHODS,
    InfeasibleMission,
    Plan,
    PlannerSettings,
    ScpStats,
    SolverFailed,
    plan,
    plan_swarm,
)
from offboard.planning.backends import BACKENDS
from offboard.planning.nonconvex.swarm import DEFAULT_METHOD
from offboard.planning.progress import (
    SLOW_S,
    announce_if_slow,
    mission_line,
    swarm_line,
)


def add_plan_parser(sub) -> None:
    """The ``plan`` subcommand on the ``offboard`` parser."""
    p = sub.add_parser("plan", help="plan a mission and print its summary")
    p.add_argument(
        "mission",
        help=f"mission file or shipped name ({', '.join(shipped_missions())})",
    )
    p.add_argument("--backend", choices=tuple(BACKENDS), default="clarabel")
    p.add_argument("--qp-solver", default="clarabel", help="qpsolvers solver name")
    p.add_argument("--facets", type=int, default=8, help="QP azimuth facets")
    p.add_argument("--steps", type=int, help="override [time].steps")
    p.add_argument("--tf", help='override [time].tf: seconds, "min" or "min_fuel"')
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--method", choices=METHODS, default=DEFAULT_METHOD, help="swarm files: how"
    )
    p.add_argument(
        "--progress-after",
        type=float,
        default=SLOW_S,
        metavar="S",
        help="say what is being planned on stderr when it takes longer than this "
        f"(default {SLOW_S:g} s; 0: at once)",
    )


def _stderr(line: str) -> None:
    print(f"offboard: {line}", file=sys.stderr, flush=True)


def _override(m: Mission, steps: int | None, tf: str | None) -> Mission:
    """Apply --steps and --tf to a loaded mission."""
    if steps is not None:
        try:
            m = m.with_steps(steps)
        except MissionError as exc:
            if exc.key != "[time].steps":
                raise
            raise MissionError("--steps", steps, exc.expected) from None
    if tf is None:
        return m
    modes = {mode.value: mode for mode in TimeMode if mode is not TimeMode.FIXED}
    if tf in modes:
        return dataclasses.replace(m, time_mode=modes[tf])
    try:
        seconds = float(tf)
    except ValueError:
        raise MissionError("--tf", tf, 'a time in s, "min" or "min_fuel"') from None
    check_tf_limit(seconds, "--tf")
    return dataclasses.replace(m.with_tf(seconds), time_mode=TimeMode.FIXED)


def _plan_json(p: Plan) -> dict[str, object]:
    out = p.summary()
    out.update(
        t=p.t.tolist(),
        position=p.position.tolist(),
        velocity=p.velocity.tolist(),
        accel=p.accel.tolist(),
        sigma=p.sigma.tolist(),
    )
    return out | _scp_summary(p)


def _scp_summary(p: Plan) -> dict[str, object]:
    """The SCP facts of a plan with keep-outs (empty for a convex plan)."""
    s = p.stats
    if not isinstance(s, ScpStats):
        return {}
    finite = lambda x: x if math.isfinite(x) else None  # noqa: E731
    return {
        "scp_iterations": s.scp_iterations,
        "scp_converged": s.converged,
        "worst_clearance_m": finite(s.worst_clearance_m),
        "clearance_resolution_m": s.clearance_resolution_m,
        "min_separation_m": finite(s.min_separation_m),
        "lossless_gaps": list(s.lossless_gaps),
    }


def _human(p: Plan, reference: Plan | None) -> str:
    s = p.stats
    lines = [
        f"mission        {p.mission}",
        f"status         {p.status} ({s.backend}, "
        + (f"{s.iterations} iterations, " if s.iterations else "")
        + f"{s.solves} solve{'s' if s.solves > 1 else ''})",
        f"tf             {p.tf:.4f} s, {p.steps} steps of {p.dt:.4f} s",
        f"fuel           {p.fuel:.6f} m/s",
        f"lossless gap   {p.lossless_gap:.2e} m/s^2 (max sigma - |u|)",
        f"between nodes  {p.intersample.violation:.2e} m worst bound violation"
        + (f" ({p.intersample.block})" if p.intersample.violation > 0 else ""),
        f"solve time     {1e3 * s.build_s:.2f} ms build + {1e3 * s.solve_s:.2f} ms "
        f"solve, {1e3 * s.total_s:.2f} ms in all",
    ]
    scp = _scp_summary(p)
    if scp:
        lines.append(
            f"SCP            {scp['scp_iterations']} iterations, "
            + ("converged" if scp["scp_converged"] else "NOT converged")
            + f", worst obstacle clearance {p.stats.worst_clearance_m:.4f} m "
            f"(+- {scp['clearance_resolution_m']:.1e} m, continuous time)"
        )
    if reference is not None:
        lines.append(
            f"vs SOCP        fuel {reference.fuel:.6f} m/s at the SOCP optimum: "
            f"{100 * (p.fuel / reference.fuel - 1):+.3f} %"
        )
    return "\n".join(lines)


def run_plan(args: argparse.Namespace) -> int:
    """``offboard plan``: returns the exit code."""
    if is_swarm_file(args.mission):
        return run_plan_swarm(args)
    try:
        mission = _override(load_mission(args.mission), args.steps, args.tf)
        settings = PlannerSettings(
            backend=args.backend, qp_solver=args.qp_solver, azimuth_facets=args.facets
        )
        with announce_if_slow(mission_line(mission), _stderr, args.progress_after):
            result = plan(mission, settings)
        reference = None
        if args.backend != "clarabel" and not args.json:
            fixed = dataclasses.replace(
                mission.with_tf(result.tf), time_mode=TimeMode.FIXED
            )
            reference = plan(fixed)
    except (MissionError, ValueError) as exc:
        print_error(args, "bad_input", str(exc))
        return EXIT_BAD_INPUT
    except InfeasibleMission as exc:
        d = exc.diagnosis
        tf_min = d.tf_min if d.tf_min is None or math.isfinite(d.tf_min) else None
        print_error(args, "infeasible", d.message, blocks=list(d.blocks), tf_min=tf_min)
        return EXIT_INFEASIBLE
    except SolverFailed as exc:
        print_error(args, "solver_failed", str(exc))
        return EXIT_SOLVER
    print(json.dumps(_plan_json(result)) if args.json else _human(result, reference))
    return EXIT_OK


def run_plan_swarm(args: argparse.Namespace) -> int:
    """``offboard plan SWARM.toml``: per-vehicle fuel and the separation."""
    try:
        swarm = load_swarm(args.mission)
        line = swarm_line(swarm, args.method)
        with announce_if_slow(line, _stderr, args.progress_after):
            result = plan_swarm(swarm, method=args.method)
    except (MissionError, ValueError) as exc:
        print_error(args, "bad_input", str(exc))
        return EXIT_BAD_INPUT
    except InfeasibleMission as exc:
        print_error(args, "infeasible", exc.diagnosis.message)
        return EXIT_INFEASIBLE
    except SolverFailed as exc:
        print_error(args, "solver_failed", str(exc))
        return EXIT_SOLVER
    if args.json:
        out = result.summary()
        for v, p in zip(out["vehicles"], result.plans, strict=True):
            v.update(position=p.position.tolist(), accel=p.accel.tolist())
        print(json.dumps(out))
        return EXIT_OK
    print(f"swarm          {result.swarm} ({len(result.plans)} vehicles, "
          f"{result.method})")  # fmt: skip
    for name, p in zip(result.vehicle_names, result.plans, strict=True):
        print(f"  {name:12s} fuel {p.fuel:.6f} m/s, lossless gap {p.lossless_gap:.1e}")
    print(f"fuel           {result.fuel:.6f} m/s in all")
    print(
        f"separation     {result.min_separation_m:.4f} m worst in continuous time "
        f"(required {result.required_separation_m} m)"
    )
    if math.isfinite(result.worst_clearance_m):
        print(f"clearance      {result.worst_clearance_m:.4f} m worst obstacle")
    print(
        f"SCP            {result.iterations} iterations, "
        + ("converged" if result.converged else "NOT converged")
        + f", {1e3 * result.solve_time_s:.1f} ms"
    )
    return EXIT_OK
