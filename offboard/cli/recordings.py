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
from offboard.recording.viewing.web_viewer import GRPC_PORT, WEB_PORT, serve_web_viewer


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
    v.add_argument(
        "--web",
        action="store_true",
        help="serve the web viewer on 127.0.0.1 and print its URL "
        "(over SSH: forward both ports, docs/recordings.md)",
    )
    v.add_argument(
        "--port", type=int, default=WEB_PORT, help="the web viewer's HTTP port (--web)"
    )
    v.add_argument(
        "--grpc-port",
        type=int,
        default=GRPC_PORT,
        help="the port the page fetches the recording from (--web)",
    )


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
    """``offboard view``: the Rerun viewer on a recording (or the web viewer)."""
    if not args.recording.is_file():
        print(f"offboard: recording: no file {args.recording}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for name, port in (("--port", args.port), ("--grpc-port", args.grpc_port)):
        if not 1 <= port <= 65535:
            print(f"offboard: {name}: {port} (expected a TCP port, 1..65535)",
                  file=sys.stderr)  # fmt: skip
            return EXIT_BAD_INPUT
    if args.port == args.grpc_port:
        print(f"offboard: --grpc-port: {args.grpc_port} (expected a port other "
              "than --port's)", file=sys.stderr)  # fmt: skip
        return EXIT_BAD_INPUT
    if not args.web:
        return subprocess.call(viewer_command(args.recording))
    stop = threading.Event()
    stop_on_signals(stop)
    try:
        return serve_web_viewer(
            args.recording,
            args.port,
            args.grpc_port,
            lambda line: print(line, flush=True),
            stop.is_set,
        )
    except RuntimeError as exc:
        print(f"offboard: web viewer: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
