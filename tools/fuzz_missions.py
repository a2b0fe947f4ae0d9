"""Fuzz the commands that read mission and swarm files: mutants of the shipped ones.

    python tools/fuzz_missions.py [--mutants 500] [--seed 0] [--commands plan,fly,swarm]

Each mutant is a shipped mission or swarm file (``offboard/mission/shipped``)
with one to three mutations (`MUTATIONS`): a value replaced by another type,
NaN, +-inf, a huge, tiny, zero or negative number; a key deleted or an
unknown one added; a value wrapped in an array or an array unwrapped, or
nested deep; a table copied many times; a number scaled by a power of ten;
the text cut short or given stray bytes. Every command that reads the file
runs on it in this process:

- ``plan``: ``offboard plan FILE --json`` (`offboard.cli.main.main`);
- ``fly``: what ``offboard fly FILE`` does before it waits for the vehicle
  (the mission read, checked against the vehicle, its link opened on a free
  local port) and then its preflight plan (`Runner.plan_mission`), with
  the exit code ``offboard fly`` gives for each error;
- ``swarm``: what ``offboard swarm FILE`` does before its vehicles' processes
  start (the swarm read and planned with the flight margins, one link per
  vehicle opened on free local ports), closed at once.

A run must end in a documented exit code (0 ok, 1 infeasible or another
flight outcome, 2 bad input, 3 solver trouble) and never in a traceback.
Prints the counts by command and exit code, and every traceback with the
mutations that caused it; exits 1 if there was one. The same mutations run
in the unit tier (``tests/cli/test_mission_fuzz.py``, a few under hypothesis).
Starts no process.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import io
import json
import math
import random
import re
import sys
import tempfile
import threading
import time
import tomllib
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import offboard

SHIPPED_DIR = Path(offboard.__file__).parent / "mission" / "shipped"
EXIT_CODES = frozenset({0, 1, 2, 3})
"""What a command reading a mission file may exit with (docs/missions.md)."""
COMMANDS = ("plan", "fly", "swarm")

# ---- writing TOML -----------------------------------------------------------

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def dumps(doc: dict[str, Any]) -> str:
    """``doc`` as TOML text: one ``key = value`` line per top-level key.

    Tables become inline tables and arrays of tables arrays of inline
    tables, so any document of TOML's types (NaN and +-inf included) is
    written, however it is nested.
    """
    return "".join(f"{_key(k)} = {_value(v)}\n" for k, v in doc.items())


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"not a TOML value: {v!r}")


# ---- mutations --------------------------------------------------------------

Path_ = tuple[str | int, ...]
"""Where a value is in a document: keys and indices from the top."""

ODD_VALUES: tuple[Any, ...] = (
    math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 1e-30, 0, 0.0, -1, -1.0,
    10**12, 2**63 - 1, -(2**63), 1e12, True, False, "", "free", "min", "x" * 300,
    [], {}, [1.0, 2.0], [math.nan] * 3, {"a": 1},
)  # fmt: skip
"""Values a mutation puts in place of another (types, NaN/inf, huge, tiny,
zero, negative, long strings, empty and odd containers)."""
UNKNOWN_KEYS = ("extra", "mass_kg", "Steps", "tf ", "velocity2", "")
"""Keys no file has: typos and oddities."""


def _paths(doc: Any, prefix: Path_ = ()) -> list[Path_]:
    """Every path in ``doc`` below the top, containers and leaves."""
    out: list[Path_] = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc)
    for k, v in items:
        out.append((*prefix, k))
        if isinstance(v, dict | list):
            out.extend(_paths(v, (*prefix, k)))
    return out


def _parent(doc: Any, path: Path_) -> Any:
    for k in path[:-1]:
        doc = doc[k]
    return doc


def _replace(doc: dict, rng: random.Random) -> str:
    path = rng.choice(_paths(doc))
    value = rng.choice(ODD_VALUES)
    _parent(doc, path)[path[-1]] = value
    return f"replace {_where(path)} by {_short(value)}"


def _delete(doc: dict, rng: random.Random) -> str:
    path = rng.choice(_paths(doc))
    parent = _parent(doc, path)
    del parent[path[-1]]
    return f"delete {_where(path)}"


def _unknown_key(doc: dict, rng: random.Random) -> str:
    tables = [()] + [p for p in _paths(doc) if isinstance(_get(doc, p), dict)]
    path = rng.choice(tables)
    key = rng.choice(UNKNOWN_KEYS)
    _get(doc, path)[key] = rng.choice(ODD_VALUES[:12])
    return f"add {_where((*path, key))}"


def _wrap(doc: dict, rng: random.Random) -> str:
    path = rng.choice(_paths(doc))
    parent = _parent(doc, path)
    depth = rng.choice((1, 2, 5, 40))
    value = parent[path[-1]]
    for _ in range(depth):
        value = [value]
    parent[path[-1]] = value
    return f"wrap {_where(path)} in {depth} arrays"


def _unwrap(doc: dict, rng: random.Random) -> str:
    lists = [p for p in _paths(doc) if isinstance(_get(doc, p), list)]
    if not lists:
        return _replace(doc, rng)
    path = rng.choice(lists)
    parent, value = _parent(doc, path), _get(doc, path)
    parent[path[-1]] = value[0] if value else {}
    return f"unwrap {_where(path)}"


def _copies(doc: dict, rng: random.Random) -> str:
    arrays = [p for p in _paths(doc) if _is_tables(_get(doc, p))]
    if not arrays:
        return _replace(doc, rng)
    path = rng.choice(arrays)
    tables = _get(doc, path)
    count = rng.choice((2, 17, 120, 3000))
    tables.extend(dict(tables[0]) for _ in range(count))
    return f"copy {_where(path)}[0] {count} times"


def _scale(doc: dict, rng: random.Random) -> str:
    numbers = [
        p
        for p in _paths(doc)
        if isinstance(_get(doc, p), int | float) and not isinstance(_get(doc, p), bool)
    ]
    if not numbers:
        return _replace(doc, rng)
    path = rng.choice(numbers)
    factor = rng.choice((-1, 1e-6, 1e-3, 0.5, 2, 10, 1e3, 1e6))
    parent = _parent(doc, path)
    value = parent[path[-1]] * factor
    if isinstance(parent[path[-1]], int) and float(value).is_integer():
        value = int(value)
    parent[path[-1]] = value
    return f"scale {_where(path)} by {factor:g}"


MUTATIONS: dict[str, Callable[[dict, random.Random], str]] = {
    "replace": _replace,
    "delete": _delete,
    "unknown_key": _unknown_key,
    "wrap": _wrap,
    "unwrap": _unwrap,
    "copies": _copies,
    "scale": _scale,
}
"""Mutations of a parsed document: each changes ``doc`` and says what it did."""
_WEIGHTED = (*sorted(MUTATIONS), "scale", "scale")
"""Scaling three times as often as the others: a scaled number keeps its
type, so more of those mutants reach the planner (exit 0, 1 or 3)."""


def _text_mutation(text: str, rng: random.Random) -> tuple[str, str]:
    """A mutation of the text itself: cut short, stray bytes, deep brackets."""
    kind = rng.choice(("cut", "bytes", "brackets"))
    at = rng.randrange(len(text) + 1)
    if kind == "cut":
        return text[:at], f"cut the text at {at}"
    if kind == "bytes":
        stray = rng.choice(("\x00", "\ufeff", "[[", "]", "= =", '"', "\\u00"))
        return text[:at] + stray + text[at:], f"insert {stray!r} at {at}"
    depth = rng.choice((20, 1000, 100_000))
    line = f"deep = {'[' * depth}1{']' * depth}\n"
    return line + text, f"prepend an array nested {depth} deep"


def _get(doc: Any, path: Path_) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def _is_tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(t, dict) for t in v)


def _where(path: Path_) -> str:
    return ".".join(str(k) for k in path) or "(top)"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass(frozen=True)
class Mutant:
    """A mutated file: what it came from, what was done, its text."""

    source: str
    mutations: tuple[str, ...]
    text: str


def shipped_sources() -> dict[str, str]:
    """The shipped missions and swarm files: name -> text."""
    return {p.stem: p.read_text() for p in sorted(SHIPPED_DIR.glob("*.toml"))}


def mutate(source: str, text: str, rng: random.Random, count: int = 0) -> Mutant:
    """``text`` (the file ``source``) with 1-3 mutations (``count`` if given).

    One mutant in eight is mutated as text (`_text_mutation`) after its
    document mutations; the others are written back with `dumps`.
    """
    doc = tomllib.loads(text)
    done = []
    for _ in range(count or rng.randint(1, 3)):
        if not _paths(doc):
            break
        name = rng.choice(_WEIGHTED)
        done.append(MUTATIONS[name](doc, rng))
    out = dumps(doc)
    if rng.random() < 0.125:
        out, what = _text_mutation(out, rng)
        done.append(what)
    return Mutant(source, tuple(done), out)


# ---- running the commands ---------------------------------------------------


@dataclass(frozen=True)
class Run:
    """A command's end: its exit code (None: it raised), output and traceback."""

    command: str
    code: int | None
    stdout: str
    stderr: str
    traceback: str = ""


def run_command(command: str, path: Path) -> Run:
    """Run ``command`` (`COMMANDS`) on the file at ``path`` in this process."""
    out, err = io.StringIO(), io.StringIO()
    code: int | None
    tb = ""
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = _COMMANDS[command](path)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
        except Exception:  # noqa: BLE001 - what the fuzzing is for
            code, tb = None, traceback.format_exc()
    return Run(command, code, out.getvalue(), err.getvalue(), tb)


def _plan(path: Path) -> int:
    from offboard.cli.main import main

    return main(["plan", str(path), "--json"])


def _fly(path: Path) -> int:
    """``offboard fly``'s file reading and preflight plan, its exit codes."""
    from offboard.cli.common import EXIT_BAD_INPUT
    from offboard.flight.config import FlyConfig
    from offboard.flight.outcome import FlightEnded
    from offboard.flight.runner import Runner
    from offboard.mission.model import MissionError
    from protocol.errors import ProtocolError

    config = FlyConfig(mission=str(path), connect="udpin:127.0.0.1:0")
    try:
        runner = Runner(config, threading.Event())
    except (MissionError, ValueError, OSError, ProtocolError) as exc:
        print(f"offboard: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        runner.plan_mission()  # the preflight, without a vehicle
    except FlightEnded as end:
        print(f"outcome: {end.outcome.value} {end.reason}", file=sys.stderr)
        return end.outcome.exit_code
    finally:
        runner.vehicle.close()
    return 0


def _swarm(path: Path) -> int:
    """``offboard swarm``'s file reading and joint plan, its exit codes."""
    from offboard.cli.common import EXIT_BAD_INPUT, EXIT_INFEASIBLE
    from offboard.mission.model import MissionError
    from offboard.mission.swarm_file import load_swarm
    from offboard.planning import InfeasibleMission
    from offboard.swarm.runner import SwarmConfig, SwarmFlight
    from protocol.errors import ProtocolError

    try:
        m = load_swarm(path).size
        config = SwarmConfig(swarm=str(path), connect=("udpin:127.0.0.1:0",) * m)
        flight = SwarmFlight(config, threading.Event())
    except (MissionError, ValueError, OSError, ProtocolError) as exc:
        print(f"offboard: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InfeasibleMission as exc:
        print(f"offboard: swarm infeasible: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    flight.close()
    return 0


_COMMANDS: dict[str, Callable[[Path], int]] = {
    "plan": _plan,
    "fly": _fly,
    "swarm": _swarm,
}


def commands_for(
    source_text: str, commands: tuple[str, ...] = COMMANDS
) -> tuple[str, ...]:
    """The commands that read a file like ``source_text`` (a mission or a swarm).

    ``offboard plan`` reads both; ``offboard fly`` a mission, ``offboard
    swarm`` a swarm file (each refuses the other kind, exit 2).
    """
    own = "swarm" if "vehicles" in tomllib.loads(source_text) else "fly"
    return tuple(c for c in commands if c in ("plan", own))


def check(run: Run) -> str:
    """What is wrong with a run ("" when nothing): a traceback or an odd code."""
    if run.traceback:
        return run.traceback
    if run.code not in EXIT_CODES:
        return f"exit code {run.code!r}, not one of {sorted(EXIT_CODES)}"
    if "Traceback (most recent call last)" in run.stdout + run.stderr:
        return "a traceback printed:\n" + run.stderr[-2000:]
    return ""


def fuzz(
    mutants: int,
    seed: int,
    commands: tuple[str, ...] = COMMANDS,
    report: Callable[[Mutant, Run, str], None] | None = None,
) -> collections.Counter:
    """Run ``mutants`` mutants through ``commands``; counts by (command, code).

    ``(command, "slowest_s")`` holds the longest run of each command, s.

    ``report(mutant, run, problem)`` gets every run (``problem`` is "" when
    nothing is wrong, `check`).
    """
    rng = random.Random(seed)
    sources = shipped_sources()
    counts: collections.Counter = collections.Counter()
    slowest: collections.Counter = collections.Counter()
    with tempfile.TemporaryDirectory(prefix="fuzz_missions_") as tmp:
        path = Path(tmp) / "mutant.toml"
        for _ in range(mutants):
            name = rng.choice(sorted(sources))
            mutant = mutate(name, sources[name], rng)
            path.write_text(mutant.text, errors="surrogateescape")
            for command in commands_for(sources[name], commands):
                t0 = time.perf_counter()
                run = run_command(command, path)
                slowest[command] = max(slowest[command], time.perf_counter() - t0)
                problem = check(run)
                counts[command, "traceback" if problem else run.code] += 1
                if report is not None:
                    report(mutant, run, problem)
    for command, seconds in slowest.items():
        counts[command, "slowest_s"] = seconds
    return counts


def main(argv: list[str] | None = None) -> int:
    """Fuzz; print counts by exit code and every traceback; 1 if any."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--mutants", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--commands", default=",".join(COMMANDS))
    parser.add_argument(
        "--show",
        type=int,
        action="append",
        default=[],
        metavar="CODE",
        help="also print the mutations and the output of each run ending in CODE",
    )
    args = parser.parse_args(argv)
    commands = tuple(c for c in args.commands.split(",") if c)
    bad = [c for c in commands if c not in COMMANDS]
    if bad:
        parser.error(f"unknown commands {bad}; choose from {', '.join(COMMANDS)}")
    found = []

    def report(mutant: Mutant, run: Run, problem: str) -> None:
        if problem:
            found.append((mutant, run, problem))
        elif run.code not in args.show:
            return
        print(f"\n{run.command} on {mutant.source}: {'; '.join(mutant.mutations)}")
        print(problem or f"exit {run.code}: {(run.stdout + run.stderr)[:600]}")

    t0 = time.perf_counter()
    counts = fuzz(args.mutants, args.seed, commands, report)
    elapsed = time.perf_counter() - t0
    print(f"\n{args.mutants} mutants (seed {args.seed}) in {elapsed:.1f} s")
    for command in commands:
        row = {k[1]: n for k, n in counts.items() if k[0] == command}
        cells = ", ".join(
            f"exit {c}: {row.pop(c)}" for c in sorted(EXIT_CODES) if c in row
        )
        cells += f", tracebacks: {row.get('traceback', 0)}"
        cells += f"; slowest run {row.get('slowest_s', 0.0):.2f} s"
        print(f"  {command:6s} {cells}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
