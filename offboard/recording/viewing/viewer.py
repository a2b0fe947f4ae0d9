"""The Rerun viewer and CLI that ship with rerun-sdk: opening and verifying.

No ``rerun`` import: the ``rerun`` binary is found in the ``rerun_cli``
package (else ``python -m rerun``) and run as a subprocess.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
"""Where a Rerun viewer started with ``rerun`` listens (``--viewer``)."""


def viewer_command(path: str | Path | None = None) -> list[str]:
    """The command that opens the Rerun viewer shipped with rerun-sdk.

    Args:
        path: a ``.rrd`` to open, or None for an empty viewer that listens
            on `DEFAULT_VIEWER_URL` (for ``--viewer``).

    Returns:
        argv for `subprocess`: the ``rerun`` binary itself (so that its pid
        is the viewer's), then ``path``.
    """
    return [*_rerun_cli(), *([] if path is None else [str(path)])]


def _rerun_cli() -> list[str]:
    """The ``rerun`` binary of rerun-sdk (no Python shim), else ``python -m``."""
    spec = importlib.util.find_spec("rerun_cli")
    for folder in [] if spec is None else spec.submodule_search_locations or []:
        binary = Path(folder) / "rerun"
        if binary.is_file() and os.access(binary, os.X_OK):
            return [str(binary)]
    return [sys.executable, "-m", "rerun"]


def verify_recording(path: str | Path, timeout_s: float = 60.0) -> tuple[bool, str]:
    """Run ``rerun rrd verify`` (the CLI that ships with rerun-sdk) on a file.

    Args:
        path: the ``.rrd`` file.
        timeout_s: wall-time limit, s.

    Returns:
        (passed, the CLI's output).
    """
    done = subprocess.run(
        [*viewer_command(), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )
    return done.returncode == 0, (done.stdout + done.stderr).strip()


def stop_process(proc: subprocess.Popen, timeout_s: float = 10.0) -> None:
    """SIGTERM ``proc``, SIGKILL it after ``timeout_s`` s; always reaped."""
    proc.terminate()
    try:
        proc.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
