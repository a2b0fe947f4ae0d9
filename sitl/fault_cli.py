"""The ``sitl`` command's fault options: link impairments and mocap outages.

    --loss P --latency S --jitter S --duplicate P --reorder P
    --outage T1:T2 (repeatable) --mocap-outage T1:T2 (repeatable)

All times are vehicle seconds (``--speed K`` scales them like everything
else). The link options act on both directions of the emulator's own UDP
link (`sitl.link.impairment`); ``--mocap-outage`` drops the
motion-capture samples taken inside the window (`sitl.physics.mocap`). A
bad value is an argparse error naming the flag, the value and what was
expected (exit status 2).
"""

from __future__ import annotations

import argparse

from sitl.link.impairment import ImpairmentConfig


def add_fault_arguments(p: argparse.ArgumentParser) -> None:
    """Add the fault options to the ``sitl`` parser."""
    g = p.add_argument_group("faults (vehicle time; link faults act both ways)")
    g.add_argument(
        "--loss",
        type=_loss,
        default=0.0,
        help="probability that a datagram is lost, 0 <= P < 1",
    )
    g.add_argument("--latency", type=_seconds, default=0.0, help="one-way delay, s")
    g.add_argument(
        "--jitter",
        type=_seconds,
        default=0.0,
        help="s; each delay is latency + uniform(-J, +J), clipped at 0",
    )
    g.add_argument(
        "--duplicate",
        type=_probability,
        default=0.0,
        help="probability that a datagram arrives twice",
    )
    g.add_argument(
        "--reorder",
        type=_probability,
        default=0.0,
        help="probability that a datagram is held behind the next one",
    )
    g.add_argument(
        "--outage",
        type=_window,
        action="append",
        default=[],
        metavar="T1:T2",
        help="link down from T1 to T2 s (repeatable)",
    )
    g.add_argument("--mocap-outage", type=_window, action="append", default=[],
                   metavar="T1:T2",
                   help="no mocap samples from T1 to T2 s (repeatable)")  # fmt: skip


def impairment_from_args(a: argparse.Namespace) -> ImpairmentConfig:
    """The link impairment from parsed arguments."""
    return ImpairmentConfig(
        loss=a.loss, latency_s=a.latency, jitter_s=a.jitter,
        duplicate=a.duplicate, reorder=a.reorder, outages=tuple(a.outage),
    )  # fmt: skip


def mocap_outages_from_args(a: argparse.Namespace) -> tuple[tuple[float, float], ...]:
    """The scripted mocap outages (vehicle s) from parsed arguments."""
    return tuple(a.mocap_outage)


def _number(text: str, whole: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if value != value:  # NaN, or not a number at all
        raise argparse.ArgumentTypeError(f"{whole!r}: expected a number")
    return value


def _probability(text: str) -> float:
    value = _number(text, text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a probability 0..1")
    return value


def _loss(text: str) -> float:
    value = _number(text, text)
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected a probability 0 <= P < 1 (for a dead link: --outage)"
        )
    return value


def _seconds(text: str) -> float:
    value = _number(text, text)
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected seconds >= 0, finite")
    return value


def _window(text: str) -> tuple[float, float]:
    """``T1:T2`` (vehicle s) with 0 <= T1 < T2, both finite."""
    parts = text.split(":")
    if len(parts) == 2:
        t1, t2 = (_number(part, text) for part in parts)
        if 0 <= t1 < t2 < float("inf"):
            return t1, t2
    raise argparse.ArgumentTypeError(
        f"{text!r}: expected T1:T2 in vehicle seconds with 0 <= T1 < T2 (e.g. 5:6.5)"
    )
