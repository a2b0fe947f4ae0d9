"""What the ``offboard`` subcommands share: exit codes, errors, signal handling."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading

EXIT_OK, EXIT_INFEASIBLE, EXIT_BAD_INPUT, EXIT_SOLVER = 0, 1, 2, 3
"""``offboard plan``: planned, infeasible, bad input, solver failure. The
flying commands exit with their outcome's code (0, 130 or 1) or 2."""


def print_error(
    args: argparse.Namespace, status: str, message: str, **extra: object
) -> None:
    """An error as ``{"status", "diagnosis"}`` JSON (``--json``) or on stderr."""
    if getattr(args, "json", False):
        print(json.dumps({"status": status, "diagnosis": {"message": message} | extra}))
    else:
        print(f"offboard: {message}", file=sys.stderr)


def stop_on_signals(stop: threading.Event) -> None:
    """From now on SIGINT and SIGTERM set ``stop`` (the flight lands, then exits)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
