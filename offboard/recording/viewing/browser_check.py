"""A web page loaded in headless Chromium: its screenshot and its console errors.

Drives Debian's ``chromium`` over the Chrome DevTools Protocol on a local
WebSocket (a minimal client on the standard library: text frames, client
masking), so no browser automation package is needed. Used to check the
web viewer of ``offboard view --web`` in a real browser: WebGPU has no
adapter on a machine without a GPU, so the viewer falls back to WebGL on
SwiftShader (``--use-angle=swiftshader``).

No ``chromium`` -> `chromium_missing` says why, and nothing is started.
"""

from __future__ import annotations

import base64
import json
import os
import select
import shutil
import socket
import struct
import subprocess
import tempfile
import time
import urllib.parse
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

from offboard.recording.viewing.viewer import stop_process

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
"""Executables tried, in order (Debian's package installs ``/usr/bin/chromium``)."""
START_TIMEOUT_S = 30.0
"""Longest wait for the browser's DevTools endpoint, s."""


def chromium_path() -> str | None:
    """The Chromium executable on PATH, or None."""
    return next((p for p in map(shutil.which, CHROMIUM_NAMES) if p), None)


def chromium_missing() -> str | None:
    """Why no headless browser can start here, or None when one can."""
    if chromium_path() is None:
        return "no chromium on PATH (Debian: apt-get install chromium)"
    return None


class DevTools:
    """One CDP session over a WebSocket: commands and the events seen so far."""

    def __init__(self, ws_url: str, timeout_s: float = 30.0):
        parts = urllib.parse.urlsplit(ws_url)
        self._sock = socket.create_connection((parts.hostname, parts.port), timeout_s)
        key = base64.b64encode(os.urandom(16)).decode()
        request = (
            f"GET {parts.path} HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\n"
            "Upgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        )
        self._sock.sendall(request.encode())
        head = b""
        while b"\r\n\r\n" not in head:
            head += self._sock.recv(1)
        if b" 101 " not in head.split(b"\r\n", 1)[0]:
            raise ConnectionError(f"DevTools refused the WebSocket: {head[:80]!r}")
        self._next_id = 0
        self.events: list[dict] = []

    def _send(self, text: str) -> None:
        data = text.encode()
        mask = os.urandom(4)
        n = len(data)
        if n < 126:
            head = struct.pack("!BB", 0x81, 0x80 | n)
        elif n < 1 << 16:
            head = struct.pack("!BBH", 0x81, 0x80 | 126, n)
        else:
            head = struct.pack("!BBQ", 0x81, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
        self._sock.sendall(head + mask + masked)

    def _exact(self, n: int) -> bytes:
        out = b""
        while len(out) < n:
            piece = self._sock.recv(n - len(out))
            if not piece:
                raise ConnectionError("DevTools closed the WebSocket")
            out += piece
        return out

    def _receive(self) -> dict:
        """The next complete text message (fragments joined), as JSON."""
        message = b""
        while True:
            b0, b1 = self._exact(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack("!H", self._exact(2))[0]
            elif n == 127:
                n = struct.unpack("!Q", self._exact(8))[0]
            payload = self._exact(n)
            if b0 & 0x0F in (0x1, 0x0):
                message += payload
                if b0 & 0x80:
                    return json.loads(message)

    def call(self, method: str, **params: object) -> dict:
        """Send a command; its result (events meanwhile go to `events`)."""
        self._next_id += 1
        self._send(
            json.dumps({"id": self._next_id, "method": method, "params": params})
        )
        while True:
            message = self._receive()
            if message.get("id") == self._next_id:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds`` (wall); whole frames only."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            readable, _, _ = select.select([self._sock], [], [], left)
            if readable:
                self.events.append(self._receive())

    def close(self) -> None:
        """Close the WebSocket (the browser keeps running)."""
        self._sock.close()


@dataclass
class PageCheck:
    """What a page showed and logged.

    Attributes:
        screenshot: the PNG of the viewport.
        errors: console errors and uncaught exceptions, as text, and failed
            requests to this machine.
        network_errors: failed requests to other hosts (there is no internet
            here: the viewer's version check, fonts, telemetry), and the
            ``TypeError: Failed to fetch`` each of them raises in the page.
    """

    screenshot: bytes = b""
    errors: list[str] = field(default_factory=list)
    network_errors: list[str] = field(default_factory=list)


def _devtools_page(port_file: Path, proc: subprocess.Popen) -> str:
    """The WebSocket URL of the browser's first page, once it listens."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline and proc.poll() is None:
        if port_file.is_file() and port_file.read_text().strip():
            port = port_file.read_text().split()[0]
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
                pages = [t for t in json.load(r) if t.get("type") == "page"]
            if pages:
                return str(pages[0]["webSocketDebuggerUrl"])
        time.sleep(0.2)
    raise RuntimeError("headless chromium did not open its DevTools endpoint")


LOCAL_HOSTS = ("127.0.0.1", "localhost", "[::1]")
"""Hosts whose failed requests are errors (the page's own server)."""
FETCH_FAILED = "TypeError: Failed to fetch"
"""What the page raises for a request that failed in the network."""


def _failed_requests(events: list[dict]) -> tuple[list[str], list[str]]:
    """Failed requests' URLs: (to this machine, to other hosts)."""
    urls = {
        e["params"]["requestId"]: e["params"]["request"]["url"]
        for e in events
        if e.get("method") == "Network.requestWillBeSent"
    }
    local, remote = [], []
    for e in events:
        if e.get("method") == "Network.loadingFailed":
            p = e["params"]
            url = urls.get(p.get("requestId"), "?")
            host = urllib.parse.urlsplit(url).hostname or ""
            text = f"{p.get('errorText', '')} {url}"
            (
                local if host in LOCAL_HOSTS or url.startswith("data:") else remote
            ).append(text)
    return local, remote


def _classify(events: list[dict], check: PageCheck) -> None:
    """Console errors and exceptions into ``check`` (offline fetches apart)."""
    local, remote = _failed_requests(events)
    check.errors += local
    check.network_errors += remote
    messages: list[str] = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            messages.append(str(d.get("exception", {}).get("description") or d))
        elif method == "Runtime.consoleAPICalled" and p.get("type") == "error":
            args = p.get("args", [])
            messages.append(
                " ".join(str(a.get("value", a.get("description"))) for a in args)
            )
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            entry = p["entry"]
            if entry.get("source") != "network":  # those are the failed requests
                messages.append(f"{entry.get('text', '')} {entry.get('url', '')}")
    fetches = [m for m in messages if m.startswith(FETCH_FAILED)]
    offline = not local and len(fetches) <= len(remote)
    for m in messages:
        if offline and m.startswith(FETCH_FAILED):
            check.network_errors.append(m.splitlines()[0])
        else:
            check.errors.append(m)


def load_page(url: str, wait_s: float = 15.0, size: tuple = (1600, 900)) -> PageCheck:
    """Load ``url`` in headless Chromium, wait, take a screenshot.

    Args:
        url: the page.
        wait_s: wall time to let it load and render, s.
        size: the viewport, pixels.

    Returns:
        The screenshot and what the console said (`PageCheck`).

    Raises:
        RuntimeError: no chromium (`chromium_missing`), or it did not start.
    """
    exe = chromium_path()
    if exe is None:
        raise RuntimeError(chromium_missing())
    profile = Path(tempfile.mkdtemp(prefix="chromium-profile-"))
    w, h = size
    proc = subprocess.Popen(
        [
            exe,
            "--headless=new",
            "--no-sandbox",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--no-first-run",
            "--disable-gpu-sandbox",
            f"--user-data-dir={profile}",
            "--remote-debugging-port=0",
            f"--window-size={w},{h}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    check = PageCheck()
    try:
        tools = DevTools(_devtools_page(profile / "DevToolsActivePort", proc))
        try:
            for domain in (
                "Runtime.enable",
                "Log.enable",
                "Page.enable",
                "Network.enable",
            ):
                tools.call(domain)
            tools.call("Page.navigate", url=url)
            tools.pump(wait_s)
            shot = tools.call("Page.captureScreenshot", format="png")
            check.screenshot = base64.b64decode(shot["data"])
            _classify(tools.events, check)
        finally:
            tools.close()
    finally:
        stop_process(proc)
        shutil.rmtree(profile, ignore_errors=True)
    return check
