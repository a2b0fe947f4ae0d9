"""No mission file breaks the commands: mutants of the shipped files, under hypothesis.

Each example takes a shipped mission or swarm file and mutates it
(`fuzz_missions.mutate`: other types, NaN and +-inf, huge, tiny and
negative numbers, missing and unknown keys, wrong and deep nesting, tables
copied many times, the text cut or given stray bytes), then runs every
command that reads such a file in this process: ``offboard plan FILE
--json``, and ``offboard fly`` (a mission) or ``offboard swarm`` (a swarm
file) up to the point before they wait for a vehicle (`fuzz_missions`
says how). Each must end in a documented exit code (0 ok, 1 infeasible,
2 bad input, 3 solver trouble) without a traceback, and ``offboard plan
--json`` must print one JSON object saying so. ``tools/fuzz_missions.py``
runs the same at scale.

Bounded for the unit tier: a few derandomized examples, no deadline.
"""

import json
import tempfile
import tomllib
from pathlib import Path

from fuzz_missions import (
    MUTATIONS,
    check,
    commands_for,
    dumps,
    mutate,
    run_command,
    shipped_sources,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

SOURCES = shipped_sources()
PLAN_STATUS = {1: "infeasible", 2: "bad_input", 3: "solver_failed"}


def _run_all(source: str, text: str) -> list[tuple[str, int | None]]:
    """Every command on ``text``; asserts each ended well. (command, code) pairs."""
    ended = []
    with tempfile.TemporaryDirectory(prefix="mission_fuzz_") as tmp:
        path = Path(tmp) / "mutant.toml"
        path.write_text(text, errors="surrogateescape")
        for command in commands_for(SOURCES[source]):
            run = run_command(command, path)
            problem = check(run)
            assert not problem, f"{command} on {source}: {problem}"
            if command == "plan":
                out = json.loads(run.stdout)  # one JSON object, whatever happened
                assert isinstance(out, dict)
                if run.code:
                    assert out["status"] == PLAN_STATUS[run.code]
                    assert out["diagnosis"]["message"]
            ended.append((command, run.code))
    return ended


@settings(
    max_examples=20,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(source=st.sampled_from(sorted(SOURCES)), rng=st.randoms(use_true_random=False))
def test_mutated_files_end_in_a_documented_exit_code(source, rng):
    mutant = mutate(source, SOURCES[source], rng)
    _run_all(source, mutant.text)


def test_every_mutation_writes_toml_the_commands_read():
    """Unmutated, the written files plan as the shipped ones do (exit 0)."""
    for source in ("table_4_2", "swap4"):
        text = dumps(tomllib.loads(SOURCES[source]))
        assert all(code == 0 for _, code in _run_all(source, text))
    assert set(MUTATIONS) == {"replace", "delete", "unknown_key", "wrap", "unwrap",
                              "copies", "scale"}  # fmt: skip


def test_a_tilt_limit_within_the_flight_margin_is_bad_input_for_fly():
    """A 5 deg tilt limit: bad input for ``offboard fly``, before its link.

    Found by the test above: the flight took its 5 deg tilt margin off the
    limit and ended in a traceback after connecting to the vehicle.
    """
    text = SOURCES["table_4_2"].replace("tilt_max_deg = 45.0", "tilt_max_deg = 5.0")
    ended = dict(_run_all("table_4_2", text))
    assert ended == {"plan": 1, "fly": 2}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.toml"
        path.write_text(text)
        run = run_command("fly", path)
    assert "[vehicle].tilt_max_deg = 5.0: expected more than the flight's tilt " in (
        run.stderr
    )
