"""The ``offboard`` command line.

``offboard plan MISSION [--backend clarabel|qpsolvers] [--json]`` plans a
mission file (or a shipped mission by name: ``offboard plan table_4_2``)
and prints a summary, or one JSON object with ``--json``. Exit codes: 0
planned; 1 the mission is infeasible (the diagnosis is printed); 2 bad
input (mission file or arguments); 3 the solver failed.

``offboard fly MISSION --connect udpin:0.0.0.0:14540 [--profile ...]``
flies it on a MAVLink vehicle (`offboard.flight.runner`); progress goes to
stderr, the summary to stdout. Exit codes: 0 completed, 130 interrupted
(landed first), 1 any other outcome, 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from offboard.cli.common import EXIT_BAD_INPUT
from offboard.cli.fly import add_fly_parser, run_fly
from offboard.cli.plan import add_plan_parser, run_plan
from offboard.cli.recordings import (
    add_recording_parsers,
    run_demo_command,
    run_report,
    run_view,
)
from offboard.cli.swarm import add_swarm_parser, run_swarm

COMMANDS = {
    "plan": run_plan,
    "fly": run_fly,
    "swarm": run_swarm,
    "demo": run_demo_command,
    "report": run_report,
    "view": run_view,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``offboard`` parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="offboard", description=__doc__.split("\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    add_plan_parser(sub)
    add_fly_parser(sub)
    add_swarm_parser(sub)
    add_recording_parsers(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``offboard`` console script."""
    args = build_parser().parse_args(argv)
    command = COMMANDS.get(args.command)
    if command is None:  # pragma: no cover - argparse enforces the choices
        return EXIT_BAD_INPUT
    return command(args)


if __name__ == "__main__":
    sys.exit(main())
