"""``offboard swarm SWARM --connect URL ...``: the command line of a swarm flight.

    offboard swarm swap4 --connect udpin:0.0.0.0:14540 [URL ...]
        [--method stacked|prioritized] [--profile NAME] [--rate HZ]
        [--sysid N ...] [--tlog-dir DIR] [--record DIR] [--json]

One ``--connect`` URL per vehicle in the swarm file's order; a single URL
for M vehicles means its port + k - 1 for vehicle k (the convention of
``sitl --vehicles M``). Progress goes to stderr, the summary to stdout.
Exit codes: 0 every vehicle completed, 130 interrupted (all landed first),
1 any other outcome, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
from pathlib import Path

from offboard.mission import MissionError
from offboard.planning import InfeasibleMission
from offboard.swarm_file import load_swarm
from offboard.swarm_runner import SwarmConfig, SwarmFlight, swarm_exit_code
from offboard.thrust_map import thrust_map_names
from protocol.errors import ProtocolError
from protocol.link import parse_udp_url

EXIT_BAD_INPUT = 2


def add_swarm_parser(sub) -> None:
    """The ``swarm`` subcommand on the ``offboard`` parser."""
    s = sub.add_parser("swarm", help="fly the vehicles of a swarm file together")
    s.add_argument("swarm", help="swarm file or shipped name (e.g. swap4)")
    s.add_argument("--connect", nargs="+", default=["udpin:0.0.0.0:14540"],
                   metavar="URL", help="a link per vehicle, or a base URL")  # fmt: skip
    s.add_argument("--method", choices=("stacked", "prioritized"), default="stacked")
    s.add_argument("--profile", default="cf1-2014", choices=thrust_map_names())
    s.add_argument("--rate", type=float, default=100.0, help="setpoints per s")
    s.add_argument("--sysid", type=int, nargs="+", help="system id per vehicle")
    s.add_argument("--tlog-dir", type=Path, help="write NAME.tlog per vehicle here")
    s.add_argument("--record", type=Path, metavar="DIR",
                   help="write swarm.rrd and flight-NAME.rrd here")  # fmt: skip
    s.add_argument("--json", action="store_true", help="print the summary as JSON")


def connect_urls(urls: list[str], m: int) -> tuple[str, ...]:
    """One URL per vehicle: as given, or one base URL counted up."""
    if len(urls) == 1 and m > 1:
        u = parse_udp_url(urls[0])
        return tuple(f"{u.mode}:{u.host}:{u.port + k}" for k in range(m))
    return tuple(urls)


def _print_human(summary: dict) -> None:
    planned = summary["planner"].get("min_separation_planned_m", math.nan)
    print(f"swarm            {summary['swarm']}: {summary['outcome']} "
          f"{summary['reason']}".rstrip())  # fmt: skip
    print(f"separation       flown {summary['min_separation_flown_m']:.3f} m, "
          f"planned {planned:.3f} m, "
          f"required {summary['min_separation_required_m']:.3f} m")  # fmt: skip
    for name, s in summary["per_vehicle"].items():
        rms = s.get("tracking_rms_m", math.nan)
        worst = s.get("tracking_max_m", math.nan)
        rate = s.get("loop", {}).get("rate_hz", math.nan)
        print(f"{name:16s} {s['outcome']:12s} tracking rms {rms:.3f} m max "
              f"{worst:.3f} m, {rate:.1f} setpoints/s")  # fmt: skip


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
        return 1
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    summary = flight.run()
    if args.json:
        print(json.dumps(summary, default=str))
    else:
        _print_human(summary)
    return swarm_exit_code(summary)
