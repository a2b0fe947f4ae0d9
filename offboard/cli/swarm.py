"""``offboard swarm SWARM --connect URL ...``: the command line of a swarm flight.

    offboard swarm swap4 --connect udpin:0.0.0.0:14540 [URL ...]
        [--method decomposed|stacked|prioritized] [--profile NAME] [--rate HZ]
        [--sysid N ...] [--tlog-dir DIR] [--record DIR] [--json]

One ``--connect`` URL per vehicle in the swarm file's order, MAVLink
(``udpin:``/``udpout:``) or CRTP through cflib (``udp://HOST:PORT``,
``radio://...``: one link per vehicle); a single URL for M vehicles means
its port + k - 1 for vehicle k (the convention of ``sitl --vehicles M``
and of its CRTP ports, CrazySim's 19850 + k; a radio URI names one
Crazyflie, so a swarm of radios gives one each). Progress goes to stderr,
the summary to stdout. Exit codes: 0 every vehicle completed, 130
interrupted (all landed first), 1 any other outcome, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path

from offboard.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INFEASIBLE,
    EXIT_SOLVER,
    stop_on_signals,
)
from offboard.flight.link.link_choice import count_up
from offboard.guidance.thrust_map import thrust_map_names
from offboard.mission.model import MissionError
from offboard.mission.swarm_file import load_swarm
from offboard.planning import InfeasibleMission, SolverFailed
from offboard.planning.nonconvex.swarm import DEFAULT_METHOD, METHODS
from offboard.swarm.runner import SwarmConfig, SwarmFlight
from protocol.errors import ProtocolError


def add_swarm_parser(sub) -> None:
    """The ``swarm`` subcommand on the ``offboard`` parser."""
    s = sub.add_parser("swarm", help="fly the vehicles of a swarm file together")
    s.add_argument("swarm", help="swarm file or shipped name (e.g. swap4)")
    s.add_argument("--connect", nargs="+", default=["udpin:0.0.0.0:14540"],
                   metavar="URL", help="a link per vehicle, or a base URL")  # fmt: skip
    s.add_argument(
        "--method",
        choices=METHODS,
        default=DEFAULT_METHOD,
        help=f"joint planning method (default {DEFAULT_METHOD}; docs/swarms.md)",
    )
    s.add_argument("--profile", default="cf1-2014", choices=thrust_map_names())
    s.add_argument("--rate", type=float, default=100.0, help="setpoints per s")
    s.add_argument("--sysid", type=int, nargs="+", help="system id per vehicle")
    s.add_argument("--tlog-dir", type=Path, help="write NAME.tlog per vehicle here")
    s.add_argument("--record", type=Path, metavar="DIR",
                   help="write swarm.rrd and flight-NAME.rrd here")  # fmt: skip
    s.add_argument("--json", action="store_true", help="print the summary as JSON")


def connect_urls(urls: list[str], m: int) -> tuple[str, ...]:
    """One URL per vehicle: as given, or one base URL counted up.

    Raises:
        ProtocolError: a bad URL, or one radio URI for several vehicles.
    """
    if len(urls) == 1 and m > 1:
        return tuple(count_up(urls[0], k) for k in range(m))
    return tuple(urls)


def run_swarm(args: argparse.Namespace) -> int:
    """``offboard swarm``: returns the exit code."""
    stop = threading.Event()
    try:
        m = load_swarm(args.swarm).size
        config = SwarmConfig(
            swarm=args.swarm, connect=connect_urls(args.connect, m),
            profile=args.profile, method=args.method, rate_hz=args.rate,
            sysids=tuple(args.sysid) if args.sysid else None, tlog_dir=args.tlog_dir,
            record_dir=args.record,
        )  # fmt: skip
        if config.sysids is not None and len(config.sysids) != m:
            raise MissionError("--sysid", list(config.sysids), f"{m} system ids")
        flight = SwarmFlight(config, stop, lambda t: print(t, file=sys.stderr))
    except (MissionError, ValueError, OSError, ProtocolError) as exc:
        print(f"offboard: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except InfeasibleMission as exc:
        print(f"offboard: swarm infeasible: {exc}", file=sys.stderr)
        return EXIT_INFEASIBLE
    except SolverFailed as exc:
        print(f"offboard: swarm plan failed: {exc}", file=sys.stderr)
        return EXIT_SOLVER
    stop_on_signals(stop)
    summary = flight.run()
    if args.json:
        print(json.dumps(summary.to_json(), default=str))
    else:
        print("\n".join(summary.human_lines()))
    return summary.exit_code
