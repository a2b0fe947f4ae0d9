"""The ``offboard`` command line.

``offboard plan MISSION [--backend clarabel|qpsolvers] [--json]`` plans a
mission file (or a shipped mission by name: ``offboard plan table_4_2``)
and prints a summary, or one JSON object with ``--json``. Exit codes: 0
planned; 1 the mission is infeasible (the diagnosis is printed); 2 bad
input (mission file or arguments); 3 the solver failed.

``offboard fly MISSION --connect udpin:0.0.0.0:14540 [--profile ...]``
flies it on a MAVLink vehicle (`offboard.runner`); progress goes to
stderr, the summary to stdout. Exit codes: 0 completed, 130 interrupted
(landed first), 1 any other outcome, 2 bad input.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from offboard.attitude import YawMode
from offboard.errors import InputError
from offboard.mission import Mission, MissionError, TimeMode
from offboard.mission_file import load_mission, shipped_missions
from offboard.outcome import Outcome
from offboard.planning import (
    InfeasibleMission,
    Plan,
    PlannerSettings,
    SolverFailed,
    plan,
)
from offboard.planning.scp import ScpStats
from offboard.planning.swarm_planner import METHODS, plan_swarm
from offboard.replanning.replanner import Arrival, ReplanSettings
from offboard.runner import FlyConfig, Runner
from offboard.swarm_cli import add_swarm_parser, run_swarm
from offboard.swarm_file import is_swarm_file, load_swarm
from offboard.thrust_map import thrust_map_names
from protocol.errors import ProtocolError

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT, EXIT_SOLVER = 0, 1, 2, 3


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="offboard", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan a mission and print its summary")
    p.add_argument(
        "mission",
        help=f"mission file or shipped name ({', '.join(shipped_missions())})",
    )
    p.add_argument("--backend", choices=("clarabel", "qpsolvers"), default="clarabel")
    p.add_argument("--qp-solver", default="clarabel", help="qpsolvers solver name")
    p.add_argument("--facets", type=int, default=8, help="QP azimuth facets")
    p.add_argument("--steps", type=int, help="override [time].steps")
    p.add_argument("--tf", help='override [time].tf: seconds, "min" or "min_fuel"')
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--method", choices=METHODS, default="stacked", help="swarm files: how"
    )
    _fly_parser(sub)
    add_swarm_parser(sub)
    d = sub.add_parser("demo", help="fly a shipped mission on the embedded SITL")
    d.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder")
    d.add_argument("--mission", default="table_4_2", help="shipped mission name")
    d.add_argument("--speed", type=float, default=2.0, help="SITL speed-up factor")
    r = sub.add_parser("report", help="render the thesis figures of a recording")
    r.add_argument("recording", type=Path)
    r.add_argument("--out", type=Path, help="folder (default: next to the file)")
    v = sub.add_parser("view", help="open a recording in the Rerun viewer")
    v.add_argument("recording", type=Path)
    return parser


def _fly_parser(sub) -> None:
    f = sub.add_parser("fly", help="fly a mission on a MAVLink vehicle")
    f.add_argument("mission", help="mission file or shipped name")
    f.add_argument(
        "--connect",
        default="udpin:0.0.0.0:14540",
        help="udpin:HOST:PORT (listen) or udpout:HOST:PORT",
    )
    f.add_argument(
        "--profile",
        default="cf1-2014",
        choices=thrust_map_names(),
        help="the vehicle's thrust map",
    )
    f.add_argument("--rate", type=float, default=100.0, help="setpoints per s")
    f.add_argument("--sysid", type=int, help="the vehicle's system id")
    f.add_argument("--tlog", type=Path, help="write the MAVLink traffic here")
    f.add_argument("--signing-key", type=Path, help="MAVLink 2 signing key file")
    f.add_argument("--yaw", choices=[m.name.lower() for m in YawMode], default="hold")
    f.add_argument("--json", action="store_true", help="print the summary as JSON")
    f.add_argument("--record", type=Path, help="write a Rerun recording (.rrd)")
    f.add_argument("--viewer", help="also stream live to a Rerun viewer at this URL")
    _replan_flags(f)


def _replan_flags(f) -> None:
    """``--replan`` and friends (`offboard.replanning`)."""
    f.add_argument(
        "--replan",
        type=float,
        nargs="?",
        const=20.0,
        metavar="HZ",
        help="replan the mission in flight (default off; 20 Hz alone)",
    )
    f.add_argument(
        "--replan-backend",
        choices=("clarabel", "qpsolvers"),
        default="clarabel",
        help="solver of the replans",
    )
    f.add_argument(
        "--replan-qp-solver",
        default="osqp",
        help="qpsolvers solver of the QP backend (warm-started)",
    )
    f.add_argument(
        "--arrival",
        choices=[a.value for a in Arrival],
        default="fixed",
        help="keep the arrival time or re-minimise it",
    )
    f.add_argument(
        "--replan-failures",
        type=int,
        default=20,
        help="rejections in a row before holding (REPLAN_FAILED)",
    )
    f.add_argument(
        "--target-sysid",
        type=int,
        help="follow FOLLOW_TARGET from this system (needs --replan)",
    )
    f.add_argument(
        "--target-link",
        default="udpin:0.0.0.0:14560",
        help="where FOLLOW_TARGET arrives (its own socket)",
    )
    f.add_argument(
        "--target-offset",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="m, world, added to the target",
    )


def _replan_settings(args: argparse.Namespace) -> ReplanSettings | None:
    if args.replan is None:
        if args.target_sysid is not None:
            raise InputError("--target-sysid", args.target_sysid, "with --replan")
        return None
    return ReplanSettings(
        rate_hz=args.replan, arrival=Arrival(args.arrival),
        backend=args.replan_backend, qp_solver=args.replan_qp_solver,
        max_failures=args.replan_failures,
    )  # fmt: skip


def run_fly(args: argparse.Namespace) -> int:
    """``offboard fly``: returns the exit code of the outcome."""
    config = FlyConfig(
        mission=args.mission, connect=args.connect, profile=args.profile,
        rate_hz=args.rate, sysid=args.sysid, tlog=args.tlog,
        signing_key=args.signing_key, yaw_mode=YawMode[args.yaw.upper()],
        record=args.record, viewer=args.viewer,
    )  # fmt: skip
    stop = threading.Event()
    try:
        config = dataclasses.replace(
            config, replan=_replan_settings(args), target_sysid=args.target_sysid,
            target_offset=tuple(args.target_offset), target_link=args.target_link,
        )  # fmt: skip
        runner = Runner(config, stop, lambda text: print(text, file=sys.stderr))
    except (MissionError, ValueError, OSError, ProtocolError) as exc:
        _error(args, "bad_input", str(exc))
        return EXIT_BAD_INPUT
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    summary = runner.run()
    if args.json:
        print(json.dumps(summary))
    else:
        for key, value in summary.items():
            print(f"{key:16s} {value}")
    return Outcome(summary["outcome"]).exit_code


def _override(m: Mission, steps: int | None, tf: str | None) -> Mission:
    """Apply --steps and --tf to a loaded mission."""
    if steps is not None:
        m = m.with_steps(steps)
    if tf is None:
        return m
    modes = {mode.value: mode for mode in TimeMode if mode is not TimeMode.FIXED}
    if tf in modes:
        return dataclasses.replace(m, time_mode=modes[tf])
    try:
        seconds = float(tf)
    except ValueError:
        raise MissionError("--tf", tf, 'a time in s, "min" or "min_fuel"') from None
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


def _error(args: argparse.Namespace, status: str, message: str, **extra) -> None:
    if args.json:
        print(json.dumps({"status": status, "diagnosis": {"message": message} | extra}))
    else:
        print(f"offboard: {message}", file=sys.stderr)


def run_plan(args: argparse.Namespace) -> int:
    """``offboard plan``: returns the exit code."""
    if is_swarm_file(args.mission):
        return run_plan_swarm(args)
    try:
        mission = _override(load_mission(args.mission), args.steps, args.tf)
        settings = PlannerSettings(
            backend=args.backend, qp_solver=args.qp_solver, azimuth_facets=args.facets
        )
        result = plan(mission, settings)
        reference = None
        if args.backend != "clarabel" and not args.json:
            fixed = dataclasses.replace(
                mission.with_tf(result.tf), time_mode=TimeMode.FIXED
            )
            reference = plan(fixed)
    except (MissionError, ValueError) as exc:
        _error(args, "bad_input", str(exc))
        return EXIT_BAD_INPUT
    except InfeasibleMission as exc:
        d = exc.diagnosis
        tf_min = d.tf_min if d.tf_min is None or math.isfinite(d.tf_min) else None
        _error(args, "infeasible", d.message, blocks=list(d.blocks), tf_min=tf_min)
        return EXIT_INFEASIBLE
    except SolverFailed as exc:
        _error(args, "solver_failed", str(exc))
        return EXIT_SOLVER
    print(json.dumps(_plan_json(result)) if args.json else _human(result, reference))
    return EXIT_OK


def run_plan_swarm(args: argparse.Namespace) -> int:
    """``offboard plan SWARM.toml``: per-vehicle fuel and the separation."""
    try:
        result = plan_swarm(load_swarm(args.mission), method=args.method)
    except (MissionError, ValueError) as exc:
        _error(args, "bad_input", str(exc))
        return EXIT_BAD_INPUT
    except InfeasibleMission as exc:
        _error(args, "infeasible", exc.diagnosis.message)
        return EXIT_INFEASIBLE
    except SolverFailed as exc:
        _error(args, "solver_failed", str(exc))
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


def run_demo_command(args: argparse.Namespace) -> int:
    """``offboard demo``: fly, write the files, print their paths."""
    from offboard.demo import run_demo

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        outcome, files = run_demo(args.out, args.mission, args.speed, print, stop)
    except (MissionError, ValueError) as exc:
        print(f"offboard: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"outcome: {outcome.value}")
    for path in files:
        print(f"wrote {path}")
    return outcome.exit_code


def run_report(args: argparse.Namespace) -> int:
    """``offboard report``: the thesis figures from a saved recording."""
    from offboard.report import render_report

    out = args.out or args.recording.with_suffix("")
    for path in render_report(args.recording, out):
        print(f"wrote {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``offboard`` console script."""
    args = _parser().parse_args(argv)
    if args.command == "plan":
        return run_plan(args)
    if args.command == "fly":
        return run_fly(args)
    if args.command == "swarm":
        return run_swarm(args)
    if args.command == "demo":
        return run_demo_command(args)
    if args.command == "report":
        return run_report(args)
    if args.command == "view":
        from offboard.recording import viewer_command

        return subprocess.call(viewer_command(args.recording))
    return EXIT_BAD_INPUT  # pragma: no cover - argparse enforces the choices


if __name__ == "__main__":
    sys.exit(main())
