"""Screenshots of a recording through the Rerun viewer's own screenshot path.

The native viewer that ships with rerun-sdk runs in a private X server
(Xvfb) and renders with Vulkan on the CPU (Mesa's lavapipe), with a fresh
``HOME`` so that no blueprint the viewer saved earlier (it keeps them
under ``~/.local/share/rerun``) replaces the recording's own. It is then
driven over its gRPC control API (`rerun.experimental.ViewerClient`):
each tab of the blueprint is made active in turn and the whole window is
captured (``take_screenshot``), and every view is checked to have data.

No display stack (Xvfb, a Vulkan driver) -> `display_stack_missing` says
why, and nothing is started.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rerun.experimental import ViewerClient

from offboard.recording.paths import TIMELINE
from offboard.recording.viewing.viewer import stop_process, viewer_command

VULKAN_ICD_DIRS = ("/usr/share/vulkan/icd.d", "/etc/vulkan/icd.d")
"""Where Vulkan drivers register (Mesa's lavapipe: ``lvp_icd.*.json``)."""
WINDOW_SIZE = (1600, 900)
"""The viewer's window, logical points (the screenshot's pixels)."""
START_TIMEOUT_S = 60.0
"""Longest wait for the viewer to answer and load the file, s."""
SETTLE_S = 4.0
"""Wait after a change before a screenshot (the start-up toasts fade), s."""


def display_stack_missing() -> str | None:
    """Why the viewer cannot render here, or None when it can.

    Returns:
        A reason naming what is missing (``Xvfb`` on PATH, a Vulkan driver
        such as Debian's ``mesa-vulkan-drivers``), or None.
    """
    if shutil.which("Xvfb") is None:
        return "no Xvfb on PATH (Debian: apt-get install xvfb)"
    icds = [p for d in VULKAN_ICD_DIRS if os.path.isdir(d) for p in os.listdir(d)]
    if not any(name.endswith(".json") for name in icds):
        return "no Vulkan driver (Debian: apt-get install mesa-vulkan-drivers)"
    return None


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class ViewerSession:
    """A native viewer on a private X server, and its control client.

    Attributes:
        client: the viewer's control API.
        log_path: the viewer's own log (stdout and stderr).
        opened_at_s: where the time cursor stood once the file had loaded,
            s on its timeline (None: no cursor reported).
    """

    client: ViewerClient
    log_path: Path
    opened_at_s: float | None = None


def _start_xvfb(home: Path) -> tuple[subprocess.Popen, str]:
    """Xvfb on the first free display (``-displayfd``); (process, DISPLAY)."""
    read_fd, write_fd = os.pipe()
    w, h = WINDOW_SIZE  # twice the window: the pointer (at the centre) is off it
    proc = subprocess.Popen(
        [
            "Xvfb",
            "-displayfd",
            str(write_fd),
            "-screen",
            "0",
            f"{2 * w}x{2 * h}x24",
            "-nolisten",
            "tcp",
        ],
        pass_fds=(write_fd,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        cwd=home,
    )
    os.close(write_fd)
    with os.fdopen(read_fd) as pipe:
        number = pipe.readline().strip()
    if not number:
        proc.kill()
        proc.wait()
        raise RuntimeError("Xvfb did not start (no display number)")
    return proc, f":{number}"


def _connect_loaded(
    url: str, viewer: subprocess.Popen, deadline: float
) -> ViewerClient:
    """A client, once the viewer has loaded a recording with views."""
    last: Exception | None = None
    while time.monotonic() < deadline and viewer.poll() is None:
        try:
            client = ViewerClient(url)
            state = client.get_state()
            # a recording (with or without timelines: a flight that never
            # took off has only its static scene), fully read, with views
            if state.recordings and not state.loading and state.views:
                return client
        except (ConnectionError, RuntimeError) as exc:  # not listening yet
            last = exc
        time.sleep(0.3)
    why = f"exited {viewer.returncode}" if viewer.poll() is not None else last
    raise TimeoutError(f"the viewer did not load the recording: {why}")


@contextlib.contextmanager
def viewer_session(path: str | Path) -> Iterator[ViewerSession]:
    """The native viewer on ``path``, under Xvfb with a fresh HOME.

    Everything started (Xvfb, the viewer) and the temporary HOME are gone
    when the block exits.

    Raises:
        RuntimeError: no display stack (`display_stack_missing`), or Xvfb
            did not start.
        TimeoutError: the viewer did not load the file in START_TIMEOUT_S.
    """
    reason = display_stack_missing()
    if reason is not None:
        raise RuntimeError(reason)
    home = Path(tempfile.mkdtemp(prefix="rerun-home-"))
    xvfb, display = _start_xvfb(home)
    port = free_tcp_port()
    log_path = home / "viewer.log"
    env = dict(os.environ, HOME=str(home), DISPLAY=display, WGPU_BACKEND="vulkan")
    env.pop("WAYLAND_DISPLAY", None)
    w, h = WINDOW_SIZE
    with open(log_path, "w") as log:
        viewer = subprocess.Popen(
            [
                *viewer_command(path),
                "--port",
                str(port),
                "--window-size",
                f"{w}x{h}",
                "--hide-welcome-screen",
            ],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            cwd=home,
        )
    try:
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        client = _connect_loaded(url, viewer, time.monotonic() + START_TIMEOUT_S)
        cursors = [r.current_time for r in client.get_state().recordings]
        opened = next((c / 1e9 for c in cursors if c is not None), None)
        time.sleep(SETTLE_S)
        yield ViewerSession(client, log_path, opened)
    finally:
        for proc in (viewer, xvfb):
            stop_process(proc)
        shutil.rmtree(home, ignore_errors=True)


def tabs_of(blueprint: dict[str, Any]) -> list[tuple[dict[str, str], str]]:
    """Every tab of a blueprint as the viewer reads it (``get_blueprint``).

    Returns:
        One (active tab per Tabs container, the tab's name) per tab, outer
        tabs first: showing a nested tab also selects the tabs around it.
    """
    parent: dict[str, str] = {}
    for key, value in blueprint.items():
        for child in value.get("ContainerBlueprint", {}).get("contents", []):
            parent[child] = key

    def selection(container: str, child: str) -> dict[str, str]:
        chosen = {container: child}
        node = container
        while node in parent:
            up = parent[node]
            if (
                blueprint[up].get("ContainerBlueprint", {}).get("container_kind")
                == "Tabs"
            ):
                chosen[up] = node
            node = up
        return chosen

    tabs = []
    for key, value in blueprint.items():
        c = value.get("ContainerBlueprint", {})
        if c.get("container_kind") != "Tabs":
            continue
        for child in c.get("contents", []):
            part = blueprint.get(child, {})
            box = part.get("ContainerBlueprint") or part.get("ViewBlueprint") or {}
            name = str(box.get("display_name", child.split("/")[-1]))
            tabs.append((selection(key, child), name))
    return sorted(tabs, key=lambda tab: len(tab[0]))


def blank_fraction(png: bytes) -> float:
    """Share of an image's pixels equal to its most common colour (1 = blank)."""
    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    _, counts = np.unique(pixels, axis=0, return_counts=True)
    return float(counts.max() / len(pixels))


@dataclass
class Rendered:
    """What `render_tabs` wrote and found.

    Attributes:
        screenshots: the PNG files written (one per tab, and the 3D view).
        view_names: every view of the blueprint, by id.
        empty_views: views with no data under their origin, or reporting
            an error or a warning (name -> why).
        scene_blank_fraction: `blank_fraction` of the first 3D view.
    """

    screenshots: list[Path] = field(default_factory=list)
    view_names: dict[str, str] = field(default_factory=dict)
    empty_views: dict[str, str] = field(default_factory=dict)
    scene_blank_fraction: float = 1.0


def _slug(name: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in name.lower()).strip("-")


def _has_data(client: ViewerClient, origin: str) -> bool:
    """Whether anything is logged at or under ``origin``."""
    try:
        schema = client.get_recording_schema(entity_path=origin, max_entities=200)
    except (RuntimeError, ConnectionError):  # "has nothing at or below" (NotFound)
        return False
    return any(e.components for e in schema.entities)


def render_tabs(
    session: ViewerSession, out_dir: Path, at_s: float | None = None
) -> Rendered:
    """Screenshot every tab of the recording's blueprint, and check its views.

    Args:
        session: a running `viewer_session`.
        out_dir: folder for ``tab-<name>.png`` and ``view-3d.png``.
        at_s: time to pause the time cursor at, s, on the timeline the
            viewer shows (a flight's vehicle time, a swarm's mission time);
            None leaves the cursor where the blueprint opens it.

    Returns:
        The files written and what was found (`Rendered`).
    """
    client = session.client
    out_dir.mkdir(parents=True, exist_ok=True)
    if at_s is not None:
        timelines = [r.current_timeline for r in client.get_state().recordings]
        timeline = next((t for t in timelines if t), TIMELINE)
        client.set_time(timeline, duration=float(at_s), play_state="paused")
    result = Rendered()
    blueprint = client.get_blueprint()
    for view in client.get_state().views:
        result.view_names[view.view_id] = view.name
        if not _has_data(client, view.origin):
            result.empty_views[view.name] = f"nothing logged under {view.origin}"
    scene = next((v for v in client.get_state().views if v.view_class == "3D"), None)
    if scene is not None:
        png = client.take_screenshot(scene.view_id)
        shot = out_dir / "view-3d.png"
        shot.write_bytes(png)
        result.screenshots.append(shot)
        result.scene_blank_fraction = blank_fraction(png)
    tabs = tabs_of(blueprint.blueprint) or [({}, "layout")]
    for chosen, name in tabs:
        if chosen:
            layout = dict(blueprint.blueprint)
            for container, child in chosen.items():
                box = dict(layout[container]["ContainerBlueprint"], active_tab=child)
                layout[container] = {"ContainerBlueprint": box}
            client.set_blueprint(layout, store_id=blueprint.store_id)
            time.sleep(SETTLE_S / 2)
        shot = out_dir / f"tab-{_slug(name)}.png"
        shot.write_bytes(client.take_screenshot())
        result.screenshots.append(shot)
        for view in client.get_state().views:
            if view.visible and view.reports:
                why = "; ".join(f"{r.severity}: {r.summary}" for r in view.reports)
                result.empty_views.setdefault(view.name, why)
    return result
