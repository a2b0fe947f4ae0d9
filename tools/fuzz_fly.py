"""Fuzz ``offboard fly`` with random feasible missions: the runner never dies.

    python tools/fuzz_fly.py [--missions 100] [--seed 0] [--profiles cf1-2014 cf21]

Each mission is a seeded thesis-like one (`thesis_like.thesis_like_mission`:
start and goal at rest in the thesis room, one or two waypoints, tf 3.5-6
s, the profile's vehicle file), and ``offboard plan FILE --json`` (in this
process) must solve it: feasible as written. Then what ``offboard fly FILE
--profile P [--stretch]`` does before a vehicle answers, without and with
``--stretch``, in this process and without a vehicle:

- the runner is built (the mission read and checked against the vehicle);
- its preflight: the mission planned with the flight's margins
  (`Runner.plan_mission`) and the take-off from the ground below the
  start, the hold and the landing (`Runner.plan_flight`);
- `Runner.run` against a local link nobody answers, with a 0.05 s connect
  deadline: ``no_vehicle`` once the mission plans (it is planned before
  the vehicle is dialled, the take-off after), else the preflight's outcome.

A run must end in a documented outcome and exit code, never in a
traceback: ``planned`` (the flight would be flown, exit 0 with a vehicle),
``margins_infeasible`` (exit 1, only without ``--stretch``; its reason
names the tf that ``--stretch`` then flies) or ``solver_failed`` (exit 3).
``plan_infeasible`` is wrong here (the missions are feasible as written),
and so is a stretched tf other than the one the reason announced.
Prints the counts by (stretch, outcome, exit code) and every problem;
exits 1 if there was one. ``tests/cli/test_fly_fuzz.py`` runs a few in
the unit tier. Starts no process.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import re
import sys
import tempfile
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from thesis_like import thesis_like_mission

from offboard.cli.main import main
from offboard.flight.config import FlyConfig
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.runner import Runner

PROFILES = ("cf1-2014", "cf21")
PLANNED = "planned"
"""The preflight planned the whole flight (with a vehicle: it flies)."""
ALLOWED = {
    False: {PLANNED, Outcome.MARGINS_INFEASIBLE.value, Outcome.SOLVER_FAILED.value},
    True: {PLANNED, Outcome.SOLVER_FAILED.value},
}
"""The preflight outcomes a feasible mission may get, without and with --stretch."""
CONNECT_TIMEOUT_S = 0.05
_ANNOUNCED = re.compile(r"--stretch flies it at ([0-9.]+) s")


@dataclass
class Fly:
    """One fuzzed ``offboard fly``: the preflight's outcome and run's."""

    seed: int
    profile: str
    stretch: bool
    preflight: str = ""
    reason: str = ""
    tf_flown: float | None = None
    mission_planned: bool = False
    run_outcome: Outcome | None = None
    traceback: str = ""

    @property
    def exit_code(self) -> int | None:
        """What ``offboard fly`` exits with for the preflight (0: planned)."""
        if self.preflight == PLANNED:
            return 0
        return Outcome(self.preflight).exit_code if self.preflight else None


def fly(path: Path, seed: int, profile: str, stretch: bool) -> Fly:
    """The preflight and run of ``offboard fly PATH`` without a vehicle."""
    out = Fly(seed, profile, stretch)
    config = FlyConfig(mission=str(path), connect="udpin:127.0.0.1:0",
                       profile=profile, stretch=stretch,
                       connect_timeout_s=CONNECT_TIMEOUT_S)  # fmt: skip
    try:
        runner = Runner(config, threading.Event())
        try:
            mission_plan = runner.plan_mission()
            out.mission_planned = True
            ground = runner.mission.start_position.copy()
            ground[2] = 0.0
            runner.plan_flight(mission_plan, ground)
            out.preflight, out.tf_flown = PLANNED, runner.mission.tf
        except FlightEnded as end:
            out.preflight, out.reason = end.outcome.value, end.reason
        out.run_outcome = runner.run().outcome  # closes the link
    except Exception:  # noqa: BLE001 - what the fuzzing is for
        out.traceback = traceback.format_exc()
    return out


def problems(plain: Fly, stretched: Fly, tf_written: float) -> list[str]:
    """What is wrong with one mission's two runs ([] when nothing)."""
    found = []
    for f in (plain, stretched):
        if f.traceback:
            found.append(f.traceback)
            continue
        if f.preflight not in ALLOWED[f.stretch]:
            found.append(f"stretch={f.stretch}: {f.preflight}: {f.reason}")
        # run() plans the mission before connecting, the take-off after it
        want = Outcome.NO_VEHICLE.value if f.mission_planned else f.preflight
        if f.run_outcome is None or f.run_outcome.value != want:
            found.append(f"stretch={f.stretch}: run ended {f.run_outcome}, not {want}")
    if plain.preflight == PLANNED and stretched.tf_flown != tf_written:
        found.append(f"--stretch changed tf {tf_written} -> {stretched.tf_flown}")
    if plain.preflight == Outcome.MARGINS_INFEASIBLE.value:
        announced = _ANNOUNCED.search(plain.reason)
        if announced is None:
            found.append(f"no stretched tf announced: {plain.reason}")
        elif stretched.preflight == PLANNED and (
            stretched.tf_flown != float(announced.group(1))
        ):
            found.append(
                f"--stretch flew tf {stretched.tf_flown}, announced {announced[1]} s"
            )
    return found


def plans(path: Path) -> bool:
    """``offboard plan PATH --json`` exits 0 (in this process, output dropped)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return main(["plan", str(path), "--json"]) == 0


def fuzz(
    missions: int,
    seed: int,
    profiles: tuple[str, ...] = PROFILES,
    report: Callable[[Fly, list[str]], None] | None = None,
) -> collections.Counter:
    """Fly ``missions`` seeds per profile, each without and with ``--stretch``.

    Returns counts by ``(stretch, preflight outcome, exit code)``, with
    ``"problems"`` and ``"missions"``. ``report(fly, problems)`` gets every
    run.
    """
    counts: collections.Counter = collections.Counter()
    with tempfile.TemporaryDirectory(prefix="fuzz_fly_") as tmp:
        for profile in profiles:
            for s in range(seed, seed + missions):
                path = thesis_like_mission(s, profile, Path(tmp))
                wrong = [] if plans(path) else ["offboard plan did not solve it"]
                runs = [fly(path, s, profile, stretch) for stretch in (False, True)]
                tf_written = float(re.search(r"^tf = ([0-9.]+)$", path.read_text(),
                                             re.MULTILINE)[1])  # fmt: skip
                wrong += problems(*runs, tf_written)
                counts["missions"] += 1
                counts["problems"] += len(wrong)
                for f in runs:
                    counts[(f.stretch, f.preflight, f.exit_code)] += 1
                    if report is not None:
                        report(f, wrong)
    return counts


def main_(argv: list[str] | None = None) -> int:
    """The command line: prints counts and problems; 1 if any problem."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--missions", type=int, default=100, help="seeds per profile")
    ap.add_argument("--seed", type=int, default=0, help="the first seed")
    ap.add_argument("--profiles", nargs="+", default=list(PROFILES))
    args = ap.parse_args(argv)

    def report(f: Fly, wrong: list[str]) -> None:
        if wrong and not f.stretch:
            print(f"seed {f.seed} {f.profile}:", *wrong, sep="\n  ", flush=True)

    counts = fuzz(args.missions, args.seed, tuple(args.profiles), report)
    print(f"{counts['missions']} missions, {counts['problems']} problems")
    rows = sorted((k for k in counts if isinstance(k, tuple)), key=str)
    for stretch, outcome, code in rows:
        flag = "--stretch" if stretch else "         "
        print(f"  {flag} {outcome:20s} exit {code}: {counts[stretch, outcome, code]}")
    return 1 if counts["problems"] else 0


if __name__ == "__main__":
    sys.exit(main_())
