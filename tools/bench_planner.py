"""Benchmark the planner against the CVXPY oracle, side by side in one process.

What is measured, on the shipped mission ``table_4_2``:

1. Fixed final time, for each grid size N (``--steps``):

   - ``planner``: ``offboard.plan(m.with_steps(N))``, the end-to-end wall
     time of the call, with the formulation (``plan.stats.build_s``) and
     solver (``plan.stats.solve_s``) parts of it. After the warm-up the
     mission's structure and Clarabel solver are cached
     (`offboard.planning.solve.parametric`): each call is a data update;
   - ``cold``: the same call on an empty cache (`ProgramCache.scratch`: a
     first plan of a new mission shape: build, assemble, Clarabel setup,
     every row; the other methods' structures are kept);
   - ``rows``: the kept structure without screening
     (``PlannerSettings(screen=False)``: every room and corridor row solved);
   - ``qoco``: ``offboard.plan`` with the "qoco" backend (kept QOCO solver);
   - ``cvxpy-loop``: ``cvxpy_oracle.solve_loop`` (one constraint per time
     step), the wall time of the whole call (Problem build + CVXPY
     compilation + Clarabel);
   - ``cvxpy-vec``: ``cvxpy_oracle.solve_vectorised`` (one constraint per
     block), timed the same way.

   The relative difference between the planner's fuel and the ``cvxpy-vec``
   objective is reported too (the largest over the paired runs).

2. The final-time searches (``TimeMode.MIN_TIME`` and ``TimeMode.MIN_FUEL``)
   through ``offboard.plan`` at ``--search-steps``: wall time, number of
   solves and the tf found; ``min_time cold`` is the minimum-time search
   on an empty cache (its probes build their shapes and solve every row on
   first use).

3. The ``qpsolvers`` backend (minimum-energy QP, polyhedral thrust set) at
   ``--qp-steps``, timed against the SOCP planner, with its fuel relative
   to the SOCP fuel.

Method: the missions are built before any timing. Every method of a
section gets one untimed warm-up call per N (imports, caches, CVXPY's
first-call costs). Then, in each repetition, the methods run round-robin,
the order rotated by one each repetition so that none always runs first or
last; ``gc.collect()`` runs before each timed call, outside the timing, and
the timing is ``time.perf_counter()`` around the call alone. A method with
fewer repeats (``--loop-repeats`` for the slow loop formulation) just drops
out of the later repetitions. Medians are reported; the script prints the
targets with PASS/MISS next to them but always exits 0 (it is a benchmark,
not a test). The targets are read on the round-robin figures (cold caches);
the planner and ``cvxpy-vec`` are also timed back to back (`back_to_back`:
the same call repeated with the collector off, as `timeit` does), which is
what a replanning loop sees, and printed beside them.

Usage::

    python tools/bench_planner.py [--steps 25 50 100 200 400] [--repeats 15]
        [--loop-repeats 5] [--json results.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import cvxpy_oracle

import offboard
from offboard import Mission, PlannerSettings, TimeMode
from offboard.planning.solve.parametric import PROGRAMS

MISSION = "table_4_2"
DEFAULT_STEPS = (25, 50, 100, 200, 400)
DEFAULT_SEARCH_STEPS = (50, 200)
DEFAULT_QP_STEPS = (50, 200)


@dataclasses.dataclass
class Run:
    """One timed call.

    Attributes:
        wall_s: wall time of the call, s.
        result: what the call returned.
    """

    wall_s: float
    result: Any


def round_robin(
    methods: dict[str, Callable[[], Any]], repeats: dict[str, int]
) -> dict[str, list[Run]]:
    """Time ``methods`` round-robin, the order rotated each repetition.

    Args:
        methods: name -> zero-argument call to time.
        repeats: name -> number of timed calls of that method.

    Returns:
        name -> the timed runs, in the order they ran.
    """
    names = list(methods)
    for name in names:  # untimed warm-up
        methods[name]()
    runs: dict[str, list[Run]] = {name: [] for name in names}
    for rep in range(max(repeats[name] for name in names)):
        shift = rep % len(names)
        for name in names[shift:] + names[:shift]:
            if len(runs[name]) >= repeats[name]:
                continue
            call = methods[name]
            gc.collect()
            t0 = time.perf_counter()
            result = call()
            wall = time.perf_counter() - t0
            runs[name].append(Run(wall, result))
    return runs


def back_to_back(call: Callable[[], Any], repeats: int) -> list[float]:
    """Wall times (s) of ``repeats`` calls in a row, the collector off (timeit's way).

    What a replanning loop sees: the planner's own caches warm. The
    round-robin figures (`round_robin`, a `gc.collect()` and the other
    methods between two calls) are the cold ones the targets are read on.
    """
    call()
    gc.collect()
    gc.disable()
    try:
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            call()
            out.append(time.perf_counter() - t0)
        return out
    finally:
        gc.enable()


def median_ms(values: list[float]) -> float:
    """Median of values in s, in ms."""
    return 1e3 * statistics.median(values)


def walls(runs: list[Run]) -> list[float]:
    """The wall times of ``runs``, s."""
    return [r.wall_s for r in runs]


def rel(a: float, b: float) -> float:
    """|a - b| / |b|."""
    return abs(a - b) / abs(b)


def version(dist: str) -> str:
    """Installed version of a distribution, or "-"."""
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "-"


def machine_info() -> dict[str, Any]:
    """Platform, CPU and library versions."""
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "cpu": cpu or "-",
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": version("numpy"),
        "scipy": version("scipy"),
        "clarabel": version("clarabel"),
        "cvxpy": version("cvxpy"),
        "qpsolvers": version("qpsolvers"),
        "qoco": version("qoco"),
    }


def bench_fixed(m: Mission, n: int, repeats: int, loop_repeats: int) -> dict[str, Any]:
    """Planner vs CVXPY loop vs CVXPY vectorised at fixed tf on N = ``n``."""
    mn = m.with_steps(n)
    qoco = PlannerSettings(backend="qoco")
    rows = PlannerSettings(screen=False)

    def cold() -> offboard.Plan:
        with PROGRAMS.scratch():
            return offboard.plan(mn)

    runs = round_robin(
        {
            "planner": lambda: offboard.plan(mn),
            "cold": cold,
            "rows": lambda: offboard.plan(mn, rows),
            "qoco": lambda: offboard.plan(mn, qoco),
            "cvxpy-loop": lambda: cvxpy_oracle.solve_loop(mn),
            "cvxpy-vec": lambda: cvxpy_oracle.solve_vectorised(mn),
        },
        {"planner": repeats, "cold": repeats, "rows": repeats, "qoco": repeats,
         "cvxpy-loop": loop_repeats, "cvxpy-vec": repeats},
    )  # fmt: skip
    planner, loop, vec = runs["planner"], runs["cvxpy-loop"], runs["cvxpy-vec"]
    for name in ("cvxpy-loop", "cvxpy-vec"):
        bad = {r.result.status for r in runs[name]} - {"optimal"}
        if bad:
            print(f"  warning: N={n} {name} status {sorted(bad)}", file=sys.stderr)
    warm_ms = median_ms(back_to_back(lambda: offboard.plan(mn), repeats))
    vec_warm_ms = median_ms(
        back_to_back(lambda: cvxpy_oracle.solve_vectorised(mn), repeats)
    )
    pl_ms = median_ms(walls(planner))
    loop_ms, vec_ms = median_ms(walls(loop)), median_ms(walls(vec))
    cold_ms, qoco_ms = median_ms(walls(runs["cold"])), median_ms(walls(runs["qoco"]))
    return {
        "steps": n,
        "planner_ms": pl_ms,
        "planner_warm_ms": warm_ms,
        "vec_warm_ms": vec_warm_ms,
        "vec_over_planner_warm": vec_warm_ms / warm_ms,
        "cold_ms": cold_ms,
        "rows_ms": median_ms(walls(runs["rows"])),
        "qoco_ms": qoco_ms,
        "vec_over_cold": vec_ms / cold_ms,
        "vec_over_qoco": vec_ms / qoco_ms,
        "rel_fuel_qoco": max(
            rel(q.result.fuel, v.result.objective)
            for q, v in zip(runs["qoco"], vec, strict=False)
        ),
        "planner_build_ms": median_ms([r.result.stats.build_s for r in planner]),
        "planner_solve_ms": median_ms([r.result.stats.solve_s for r in planner]),
        "planner_iterations": planner[0].result.stats.iterations,
        "loop_ms": loop_ms,
        "loop_setup_ms": median_ms([r.result.setup_s for r in loop]),
        "loop_solve_ms": median_ms([r.result.solve_s for r in loop]),
        "vec_ms": vec_ms,
        "vec_setup_ms": median_ms([r.result.setup_s for r in vec]),
        "vec_solve_ms": median_ms([r.result.solve_s for r in vec]),
        "loop_over_planner": loop_ms / pl_ms,
        "vec_over_planner": vec_ms / pl_ms,
        "planner_fuel": planner[0].result.fuel,
        "vec_objective": vec[0].result.objective,
        "rel_obj_diff_vec": max(
            rel(p.result.fuel, v.result.objective)
            for p, v in zip(planner, vec, strict=False)
        ),
        "rel_obj_diff_loop": max(
            rel(p.result.fuel, lo.result.objective)
            for p, lo in zip(planner, loop, strict=False)
        ),
        "repeats": {name: len(r) for name, r in runs.items()},
        "samples_ms": {name: [1e3 * w for w in walls(r)] for name, r in runs.items()},
    }


def bench_search(m: Mission, n: int, repeats: int) -> dict[str, Any]:
    """The min-time and min-fuel tf searches on N = ``n``."""
    modes = {
        "min_time": dataclasses.replace(m.with_steps(n), time_mode=TimeMode.MIN_TIME),
        "min_fuel": dataclasses.replace(m.with_steps(n), time_mode=TimeMode.MIN_FUEL),
    }

    def cold() -> offboard.Plan:
        with PROGRAMS.scratch():
            return offboard.plan(modes["min_time"])

    calls = {name: (lambda mm=mm: offboard.plan(mm)) for name, mm in modes.items()}
    calls["min_time cold"] = cold
    runs = round_robin(calls, dict.fromkeys(calls, repeats))
    out: dict[str, Any] = {"steps": n}
    for name, rs in runs.items():
        first = rs[0].result
        out[name] = {
            "ms": median_ms(walls(rs)),
            "solves": first.stats.solves,
            "tf": first.tf,
            "fuel": first.fuel,
            "repeats": len(rs),
            "samples_ms": [1e3 * w for w in walls(rs)],
        }
    return out


def bench_qp(m: Mission, n: int, repeats: int) -> dict[str, Any]:
    """The qpsolvers backend against the SOCP planner on N = ``n``."""
    mn = m.with_steps(n)
    qp_settings = PlannerSettings(backend="qpsolvers")
    runs = round_robin(
        {
            "socp": lambda: offboard.plan(mn),
            "qp": lambda: offboard.plan(mn, qp_settings),
        },
        {"socp": repeats, "qp": repeats},
    )
    socp, qp = runs["socp"], runs["qp"]
    socp_fuel, qp_fuel = socp[0].result.fuel, qp[0].result.fuel
    return {
        "steps": n,
        "backend": qp[0].result.stats.backend,
        "qp_ms": median_ms(walls(qp)),
        "socp_ms": median_ms(walls(socp)),
        "qp_fuel": qp_fuel,
        "socp_fuel": socp_fuel,
        "fuel_rel_to_socp": (qp_fuel - socp_fuel) / socp_fuel,
        "repeats": {name: len(r) for name, r in runs.items()},
    }


def targets(
    fixed: dict[int, dict[str, Any]], search: dict[int, dict[str, Any]]
) -> list[dict[str, Any]]:
    """The targets, their measured values and PASS/MISS (None: not measured)."""

    def get(table: dict[int, dict[str, Any]], n: int, *keys: str) -> float | None:
        value: Any = table.get(n)
        for key in keys:
            if value is None:
                return None
            value = value.get(key)
        return value

    rows = [  # issue 15's figures
        ("N=50 planner median", get(fixed, 50, "planner_ms"), "<=", 1.5, "ms"),
        ("N=50 vec/planner", get(fixed, 50, "vec_over_planner"), ">=", 10.0, "x"),
        ("N=200 planner median", get(fixed, 200, "planner_ms"), "<=", 6.0, "ms"),
        ("N=200 vec/planner", get(fixed, 200, "vec_over_planner"), ">=", 6.0, "x"),
        ("N=50 min-time search", get(search, 50, "min_time", "ms"), "<=", 12.0, "ms"),
    ]
    out = []
    for name, value, op, limit, unit in rows:
        if value is None:
            verdict = None
        else:
            verdict = value <= limit if op == "<=" else value >= limit
        out.append(
            {
                "target": name,
                "value": value,
                "op": op,
                "limit": limit,
                "unit": unit,
                "pass": verdict,
            }
        )
    return out


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--steps",
        type=int,
        nargs="+",
        default=list(DEFAULT_STEPS),
        help="grid sizes N for the fixed-tf comparison (default: %(default)s)",
    )
    p.add_argument(
        "--repeats",
        type=int,
        default=15,
        help="timed runs per method and N (default: %(default)s)",
    )
    p.add_argument(
        "--loop-repeats",
        type=int,
        default=5,
        help="timed runs of the slow cvxpy-loop per N (default: %(default)s)",
    )
    p.add_argument(
        "--search-steps",
        type=int,
        nargs="*",
        default=list(DEFAULT_SEARCH_STEPS),
        help="N for the min-time / min-fuel searches (default: %(default)s)",
    )
    p.add_argument(
        "--qp-steps",
        type=int,
        nargs="*",
        default=list(DEFAULT_QP_STEPS),
        help="N for the qpsolvers backend (default: %(default)s)",
    )
    p.add_argument("--json", type=Path, metavar="PATH", help="write results here")
    args = p.parse_args(argv)
    if args.repeats < 1 or args.loop_repeats < 1:
        p.error("--repeats and --loop-repeats must be >= 1")
    if any(n < 2 for n in args.steps + args.search_steps + args.qp_steps):
        p.error("every N must be >= 2")
    return args


def _fmt(value: float | None, unit: str) -> str:
    if value is None:
        return "n/a"
    return f"{value:.1f}x" if unit == "x" else f"{value:.2f} {unit}"


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark, print the tables, optionally write JSON; return 0."""
    args = parse_args(argv)
    info = machine_info()
    print("Machine:")
    for key, value in info.items():
        print(f"  {key:<10} {value}")
    m = offboard.load_mission(MISSION)
    print(
        f"\nMission {MISSION!r}: tf = {m.tf} s, time_mode = {m.time_mode.value}; "
        f"repeats = {args.repeats} (cvxpy-loop {args.loop_repeats}), medians, "
        "1 warm-up each, round-robin with rotated order, gc.collect() untimed."
    )

    print("\nFixed tf: end-to-end wall time per call, ms (median)")
    header = (
        f"{'N':>5} | {'planner':>8} {'(build / solve)':>17} | {'cold':>6} "
        f"{'rows':>6} {'qoco':>6} | {'cvxpy-loop':>10} {'loop/pl':>8} | "
        f"{'cvxpy-vec':>9} {'vec/pl':>7} {'vec/cold':>8} {'vec/qoco':>8} | "
        f"{'rel obj diff':>12} {'(qoco)':>8}"
    )
    print(header)
    print("-" * len(header))
    fixed: dict[int, dict[str, Any]] = {}
    for n in args.steps:
        r = bench_fixed(m, n, args.repeats, args.loop_repeats)
        fixed[n] = r
        split = f"({r['planner_build_ms']:.2f} / {r['planner_solve_ms']:.2f})"
        print(
            f"{n:>5} | {r['planner_ms']:>8.2f} {split:>17} | {r['cold_ms']:>6.2f} "
            f"{r['rows_ms']:>6.2f} {r['qoco_ms']:>6.2f} | {r['loop_ms']:>10.1f} "
            f"{r['loop_over_planner']:>7.1f}x | {r['vec_ms']:>9.1f} "
            f"{r['vec_over_planner']:>6.1f}x {r['vec_over_cold']:>7.1f}x "
            f"{r['vec_over_qoco']:>7.1f}x | {r['rel_obj_diff_vec']:>12.1e} "
            f"{r['rel_fuel_qoco']:>8.1e}",
            flush=True,
        )
    print("  back to back (the same call repeated, gc off, caches warm):")
    for n in args.steps:
        r = fixed[n]
        print(
            f"{n:>5} | planner {r['planner_warm_ms']:.2f} ms, cvxpy-vec "
            f"{r['vec_warm_ms']:.1f} ms, vec/planner {r['vec_over_planner_warm']:.1f}x"
        )
    print(
        "  planner build/solve: formulation (a cached structure's data update) "
        "and Clarabel (update + solve) parts from plan.stats; cold: on an "
        "empty cache (a first plan); rows: no screening (every room and corridor "
        "row solved); qoco: the qoco backend; rel obj diff = max "
        "|fuel - vec objective| / |vec objective|."
    )

    search: dict[int, dict[str, Any]] = {}
    if args.search_steps:
        print("\nFinal-time searches with offboard.plan (median)")
        header = (
            f"{'N':>5} | {'mode':<13} | {'ms':>8} | {'solves':>6} | {'tf, s':>8} | "
            f"{'fuel, m/s':>9}"
        )
        print(header)
        print("-" * len(header))
        for n in args.search_steps:
            r = bench_search(m, n, args.repeats)
            search[n] = r
            for mode in ("min_time", "min_time cold", "min_fuel"):
                s = r[mode]
                print(
                    f"{n:>5} | {mode:<13} | {s['ms']:>8.2f} | {s['solves']:>6} | "
                    f"{s['tf']:>8.4f} | {s['fuel']:>9.4f}",
                    flush=True,
                )

    qp: dict[int, dict[str, Any]] = {}
    if args.qp_steps:
        print("\nqpsolvers backend vs SOCP (clarabel), fixed tf (median)")
        header = (
            f"{'N':>5} | {'backend':<18} | {'qp ms':>8} | {'socp ms':>8} | "
            f"{'qp fuel':>9} | {'socp fuel':>9} | {'fuel vs socp':>12}"
        )
        print(header)
        print("-" * len(header))
        for n in args.qp_steps:
            r = bench_qp(m, n, args.repeats)
            qp[n] = r
            print(
                f"{n:>5} | {r['backend']:<18} | {r['qp_ms']:>8.2f} | "
                f"{r['socp_ms']:>8.2f} | {r['qp_fuel']:>9.4f} | "
                f"{r['socp_fuel']:>9.4f} | {100 * r['fuel_rel_to_socp']:>+11.3f}%",
                flush=True,
            )

    verdicts = targets(fixed, search)
    print("\nTargets")
    for t in verdicts:
        mark = {True: "PASS", False: "MISS", None: "n/a"}[t["pass"]]
        limit = _fmt(t["limit"], t["unit"])
        value = _fmt(t["value"], t["unit"])
        print(f"  {t['target']:<22} {t['op']} {limit:>8}: {value:>10}  {mark}")

    if args.json is not None:
        out = {
            "mission": MISSION,
            "machine": info,
            "config": {
                "steps": args.steps,
                "repeats": args.repeats,
                "loop_repeats": args.loop_repeats,
                "search_steps": args.search_steps,
                "qp_steps": args.qp_steps,
            },
            "fixed": [fixed[n] for n in args.steps],
            "search": [search[n] for n in args.search_steps],
            "qpsolvers": [qp[n] for n in args.qp_steps],
            "targets": verdicts,
        }
        text = json.dumps(out, indent=2, default=_json_default)
        args.json.write_text(text + "\n")
        print(f"\nwrote {args.json}")
    return 0


def _json_default(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


if __name__ == "__main__":
    sys.exit(main())
