"""The Rerun web viewer served on localhost with a recording (``offboard view --web``).

The ``rerun`` binary that ships with rerun-sdk serves two ports: the web
viewer's page over HTTP (``web_port``, 9090 by default) and the recording
over gRPC (``grpc_port``, 9876), both bound to 127.0.0.1 only. The page's
URL names the gRPC proxy (``?url=rerun+http://127.0.0.1:<grpc>/proxy``)
and the browser fetches the recording from it, so a remote user forwards
both ports over SSH (``ssh -L 9090:127.0.0.1:9090 -L 9876:127.0.0.1:9876
host``) and opens the same URL on their own machine (docs/recordings.md).
"""

from __future__ import annotations

import subprocess
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable
from pathlib import Path

from offboard.recording.viewing.viewer import stop_process, viewer_command

WEB_PORT, GRPC_PORT = 9090, 9876
"""The web viewer's HTTP port and the gRPC proxy's port (rerun's defaults)."""
BIND = "127.0.0.1"
"""Where both listen: this machine only (reach it over SSH forwarding)."""
READY_TIMEOUT_S = 30.0
"""Longest wait for the web viewer's page to answer, s."""


def web_viewer_url(web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT) -> str:
    """The page that shows the served recording (``http://127.0.0.1:9090/?url=...``)."""
    proxy = f"rerun+http://{BIND}:{grpc_port}/proxy"
    query = urllib.parse.urlencode({"url": proxy})
    return f"http://{BIND}:{web_port}/?{query}"


def web_viewer_command(
    path: str | Path, web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT
) -> list[str]:
    """The argv of the ``rerun`` binary serving ``path`` to the web viewer."""
    return [
        *viewer_command(path),
        "--serve-web",
        "--bind",
        BIND,
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
    ]


def wait_for_page(url: str, proc: subprocess.Popen, timeout_s: float) -> None:
    """Until ``url`` answers HTTP 200.

    Raises:
        RuntimeError: the server exited first, or ``timeout_s`` passed.
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the web viewer exited with code {proc.returncode}")
        try:
            with urllib.request.urlopen(url, timeout=2.0) as answer:
                if answer.status == 200:
                    return
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            pass
        time.sleep(0.2)
    raise RuntimeError(f"the web viewer did not answer at {url} in {timeout_s:g} s")


def start_web_viewer(
    path: str | Path, web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT
) -> tuple[subprocess.Popen, str]:
    """Serve ``path`` and wait until the page answers.

    Returns:
        (the server process, to terminate when done; the page's URL).

    Raises:
        RuntimeError: the server did not come up (a port taken, say); it is
            stopped.
    """
    log = tempfile.TemporaryFile(mode="w+")  # the server's own messages
    proc = subprocess.Popen(
        web_viewer_command(path, web_port, grpc_port),
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    url = web_viewer_url(web_port, grpc_port)
    try:
        wait_for_page(f"http://{BIND}:{web_port}/", proc, READY_TIMEOUT_S)
        time.sleep(0.5)  # another server on the port answers too: ours then exits
        if proc.poll() is not None:
            raise RuntimeError(f"the web viewer exited with code {proc.returncode}")
    except RuntimeError as exc:
        stop_web_viewer(proc)
        log.seek(0)
        lines = [ln for ln in log.read().splitlines() if ln.strip()]
        raise RuntimeError(f"{exc}: {lines[-1] if lines else ''}") from None
    finally:
        log.close()  # the child keeps its own descriptor
    return proc, url


def stop_web_viewer(proc: subprocess.Popen) -> None:
    """Terminate the server (kill it after 5 s)."""
    if proc.poll() is None:
        stop_process(proc, timeout_s=5.0)


def serve_web_viewer(
    path: str | Path,
    web_port: int = WEB_PORT,
    grpc_port: int = GRPC_PORT,
    announce: Callable[[str], None] = print,
    stop: Callable[[], bool] = lambda: False,
) -> int:
    """Serve ``path`` until ``stop()`` or the server ends; announce the URL.

    Returns:
        0 when stopped, else the server's exit code.
    """
    proc, url = start_web_viewer(path, web_port, grpc_port)
    announce(f"web viewer: {url}")
    forward = f"-L {web_port}:{BIND}:{web_port} -L {grpc_port}:{BIND}:{grpc_port}"
    announce(f"over SSH: ssh {forward} HOST, then open the URL (Ctrl-C stops)")
    try:
        while proc.poll() is None and not stop():
            time.sleep(0.2)
    finally:
        code = proc.poll()
        stop_web_viewer(proc)
    return 0 if code is None else code
