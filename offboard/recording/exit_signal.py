"""SIGTERM while a recording is open: unwind like Ctrl-C, so the file closes.

A process killed with SIGTERM's default disposition dies without running
``atexit``, and its recording has no footer. While a recorder is open,
`map_sigterm` makes SIGTERM raise ``SystemExit(143)`` instead (only when
its disposition is the default: a handler the caller installed, like the
CLI's, is left alone), and `restore_sigterm` puts the default back.
"""

from __future__ import annotations

import signal
import threading


def exit_on_sigterm(signum: int, _frame: object) -> None:
    """Unwind like Ctrl-C would, so that the recording gets its footer."""
    raise SystemExit(128 + signum)


def map_sigterm() -> object:
    """SIGTERM -> `exit_on_sigterm`, if its disposition is the default.

    Returns:
        The disposition to restore (``SIG_DFL``), or None when nothing was
        changed (not the main thread, or a handler was installed).
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        return None
    signal.signal(signal.SIGTERM, exit_on_sigterm)
    return signal.SIG_DFL


def restore_sigterm(previous: object) -> None:
    """Undo `map_sigterm` (``previous``: what it returned).

    Left alone if someone installed another handler since.
    """
    if previous is None or threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) is exit_on_sigterm:
        signal.signal(signal.SIGTERM, previous)  # type: ignore[arg-type]
