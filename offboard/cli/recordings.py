"""``offboard demo``, ``offboard report`` and ``offboard view``."""

from __future__ import annotations

import argparse
import subprocess
import sys
import threading
from pathlib import Path

from offboard.cli.common import EXIT_BAD_INPUT, EXIT_OK, stop_on_signals
from offboard.demo import run_demo
from offboard.flight.link import LinkKind
from offboard.mission.model import MissionError
from offboard.recording import viewer_command
from offboard.recording.report import render_report


def add_recording_parsers(sub) -> None:
    """The ``demo``, ``report`` and ``view`` subcommands."""
    d = sub.add_parser("demo", help="fly a shipped mission on the embedded SITL")
    d.add_argument("--out", type=Path, default=Path("demo-out"), help="output folder")
    d.add_argument("--mission", default="table_4_2", help="shipped mission name")
    d.add_argument("--speed", type=float, default=2.0, help="SITL speed-up factor")
    d.add_argument("--link", choices=[k.value for k in LinkKind],
                   default=LinkKind.MAVLINK.value,
                   help="fly over MAVLink, or over CRTP through cflib (a CRTP-only "
                   "SITL; flight.crtplog instead of flight.tlog)")  # fmt: skip
    r = sub.add_parser("report", help="render the thesis figures of a recording")
    r.add_argument("recording", type=Path)
    r.add_argument("--out", type=Path, help="folder (default: next to the file)")
    v = sub.add_parser("view", help="open a recording in the Rerun viewer")
    v.add_argument("recording", type=Path)


def run_demo_command(args: argparse.Namespace) -> int:
    """``offboard demo``: fly, write the files, print their paths."""
    stop = threading.Event()
    stop_on_signals(stop)
    try:
        outcome, files = run_demo(args.out, args.mission, args.speed, print, stop,
                                  LinkKind(args.link))  # fmt: skip
    except (MissionError, ValueError) as exc:
        print(f"offboard: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"outcome: {outcome.value}")
    for path in files:
        print(f"wrote {path}")
    return outcome.exit_code


def run_report(args: argparse.Namespace) -> int:
    """``offboard report``: the thesis figures from a saved recording."""
    out = args.out or args.recording.with_suffix("")
    for path in render_report(args.recording, out):
        print(f"wrote {path}")
    return EXIT_OK


def run_view(args: argparse.Namespace) -> int:
    """``offboard view``: the Rerun viewer on a recording; its exit code."""
    return subprocess.call(viewer_command(args.recording))
