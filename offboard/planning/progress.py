"""A progress line for a plan that takes long: said after a delay, never before.

Most plans take milliseconds and print nothing. A large one (thousands of
steps, a minimum-time search, the diagnosis of an infeasible mission, a
swarm) can take seconds; after `SLOW_S` without an answer the caller's
``emit`` gets one line saying what is being planned (``planning table_4_2
(N = 5000, fixed tf = 4 s, 1 waypoint) ...``), and when the plan ends a
second one saying how long it took. The planner does no I/O: ``emit`` is
the caller's (stderr for ``offboard plan``, the flight's progress for
``offboard fly``).

The delay runs on a timer thread (`start_timer`); the timer and the clock
are arguments, so the mechanism is tested without waiting.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from offboard.mission.model import Mission, TimeMode
from offboard.mission.swarm import Swarm

SLOW_S = 1.0
"""A plan running longer than this gets a progress line, s."""

Emit = Callable[[str], None]
"""Gets one line of progress (no newline)."""
Timer = Callable[[float, Callable[[], None]], Callable[[], None]]
"""``timer(delay_s, fire) -> cancel``: calls ``fire`` once after ``delay_s``
unless ``cancel()`` came first."""


def start_timer(delay_s: float, fire: Callable[[], None]) -> Callable[[], None]:
    """A daemon `threading.Timer` calling ``fire`` after ``delay_s``; its cancel."""
    timer = threading.Timer(delay_s, fire)
    timer.daemon = True
    timer.start()
    return timer.cancel


@contextmanager
def announce_if_slow(
    what: str,
    emit: Emit,
    after_s: float | None = None,
    *,
    clock: Callable[[], float] = time.monotonic,
    timer: Timer = start_timer,
) -> Iterator[None]:
    """Emit ``"{what} ..."`` if the block runs ``after_s`` or longer, then its time.

    Args:
        what: what is being done (`mission_line`, `swarm_line`).
        emit: gets the lines.
        after_s: the delay, s (None: `SLOW_S`, read at the call); at or
            below 0 the line is said at once.
        clock: seconds, for the time taken.
        timer: starts the delay (`start_timer`).

    Yields:
        Nothing; the block runs while the timer waits.
    """
    if after_s is None:
        after_s = SLOW_S
    t0 = clock()
    lock = threading.Lock()
    state = {"done": False, "said": False}

    def fire() -> None:
        with lock:
            if state["done"]:
                return
            state["said"] = True
            emit(f"{what} ...")

    cancel = (lambda: None) if after_s <= 0 else timer(after_s, fire)
    if after_s <= 0:
        fire()
    try:
        yield
    finally:
        with lock:
            state["done"] = True
        cancel()
        if state["said"]:
            emit(f"{what}: done in {clock() - t0:.1f} s")


def mission_line(m: Mission) -> str:
    """What planning ``m`` is, in a few words: its name, N, tf and constraints."""
    if m.time_mode is TimeMode.FIXED:
        tf = f"fixed tf = {m.tf:g} s"
    else:
        tf = f"tf = {m.time_mode.value}"
    parts = [f"N = {m.steps}", tf]
    for count, noun in (
        (len(m.waypoints), "waypoint"),
        (len(m.corridors), "corridor"),
        (len(m.obstacles), "obstacle"),
    ):
        if count:
            parts.append(f"{count} {noun}{'s' if count > 1 else ''}")
    return f"planning {m.name} ({', '.join(parts)})"


def swarm_line(s: Swarm, method: str) -> str:
    """What planning the swarm ``s`` jointly is, in a few words."""
    steps = s.missions[0].steps if s.missions else 0
    return f"planning swarm {s.name} ({s.size} vehicles, N = {steps}, {method})"
