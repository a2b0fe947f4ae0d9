"""Screenshots of a recording's default layout, tab by tab, in the native viewer.

    python tools/render_recording.py FILE.rrd --out DIR [--at SECONDS]

Runs the Rerun viewer that ships with rerun-sdk under Xvfb (Vulkan on the
CPU through Mesa's lavapipe) with a fresh HOME, and captures every tab of
the recording's blueprint through the viewer's own screenshot path
(`offboard.recording.viewing.render`). Prints the files written, the share of the
3D view that is background, and any view without data. Exit codes: 0 ok,
1 a view has no data, the 3D view is blank or the viewer failed (did not
load the file in time, say), 2 bad input or no display stack (the reason
is printed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from offboard.recording.viewing.render import (
    display_stack_missing,
    render_tabs,
    viewer_session,
)

BLANK_LIMIT = 0.98
"""A 3D view whose most common colour covers more than this is blank."""


def main(argv: list[str] | None = None) -> int:
    """Render the tabs; see the module docstring for the exit codes."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--at",
        type=float,
        default=None,
        help="pause at this vehicle time, s (default: as it opens)",
    )
    args = parser.parse_args(argv)
    if not args.recording.is_file():
        print(f"render_recording: no file {args.recording}", file=sys.stderr)
        return 2
    reason = display_stack_missing()
    if reason is not None:
        print(f"render_recording: cannot render here: {reason}", file=sys.stderr)
        return 2
    try:
        with viewer_session(args.recording) as session:
            opened = session.opened_at_s
            result = render_tabs(session, args.out, args.at)
    except (TimeoutError, RuntimeError, ConnectionError) as exc:
        print(f"render_recording: the viewer failed: {exc}", file=sys.stderr)
        return 1
    if opened is not None:
        print(f"opened with the time cursor at {opened:.2f} s")
    for path in result.screenshots:
        print(f"wrote {path}")
    print(f"3D view background share: {result.scene_blank_fraction:.3f}")
    for name, why in result.empty_views.items():
        print(f"view without data: {name}: {why}")
    blank = result.scene_blank_fraction > BLANK_LIMIT
    return 1 if blank or result.empty_views else 0


if __name__ == "__main__":
    sys.exit(main())
