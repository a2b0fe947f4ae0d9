"""A seeded model of a bad radio link: loss, latency, jitter, duplicates, reordering.

The emulator impairs its own UDP link (``python -m sitl --loss 0.2 ...``),
so tests of link faults need no external tools (no ``tc netem``). One
`Impairment` models one direction; the emulator runs one for what it sends
and one for what it receives (before decoding). It is pure: datagrams go in
with the vehicle time they were offered at and come out of `due` at the
vehicle time they arrive; no sockets, no wall clock.

Per datagram offered at vehicle time ``t`` (all times vehicle seconds, so
``--speed K`` scales them with everything else):

- inside a scripted outage ``t1 <= t < t2`` it is dropped, and so is one
  whose arrival would fall inside an outage (the link is down both ways);
- else it is lost with probability ``loss``;
- else it arrives at ``t + max(0, latency + U(-jitter, +jitter))`` (uniform
  jitter, clipped at zero), so datagrams spaced closer than the jitter
  arrive out of order naturally;
- with probability ``duplicate`` a second copy arrives, with its own delay;
- with probability ``reorder`` it is held back and arrives right after the
  next datagram offered (or after ``REORDER_HOLD_S`` if none comes).

Ties in arrival time keep the order of offering.
"""

from __future__ import annotations

import heapq
import math
import random
from dataclasses import dataclass, field
from typing import Generic, TypeVar

T = TypeVar("T")
"""A datagram, or whatever travels with it (e.g. its sender's address)."""

REORDER_HOLD_S = 0.05
"""Longest a held-back datagram waits for the next one [vehicle s]."""


@dataclass(frozen=True)
class ImpairmentConfig:
    """Link impairments, applied in each direction independently.

    Attributes:
        loss: Probability that a datagram is lost, 0 <= p < 1.
        latency_s: Mean one-way delay [vehicle s], >= 0.
        jitter_s: Half-width of the uniform delay spread [vehicle s], >= 0.
        duplicate: Probability that a datagram arrives twice, 0 <= p <= 1.
        reorder: Probability that a datagram is held behind the next one,
            0 <= p <= 1.
        outages: Scripted link-down windows ``(t1, t2)`` [vehicle s],
            0 <= t1 < t2.
    """

    loss: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    outages: tuple[tuple[float, float], ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "outages", tuple((float(a), float(b)) for a, b in self.outages)
        )
        checks = [
            (0 <= self.loss < 1, "loss", self.loss, "a probability 0 <= p < 1"),
            (0 <= self.duplicate <= 1, "duplicate", self.duplicate, "0 <= p <= 1"),
            (0 <= self.reorder <= 1, "reorder", self.reorder, "0 <= p <= 1"),
            (_finite_nonneg(self.latency_s), "latency_s", self.latency_s, ">= 0 s"),
            (_finite_nonneg(self.jitter_s), "jitter_s", self.jitter_s, ">= 0 s"),
        ]
        for ok, name, value, expected in checks:
            if not ok:
                raise ValueError(f"link {name} = {value!r}: expected {expected}")
        for a, b in self.outages:
            if not (_finite_nonneg(a) and math.isfinite(b) and a < b):
                raise ValueError(
                    f"link outage {a!r}:{b!r}: expected T1:T2 with 0 <= T1 < T2 "
                    "(vehicle s)"
                )

    @property
    def active(self) -> bool:
        """True if this changes anything (else the link is used as is)."""
        return bool(
            self.loss or self.latency_s or self.jitter_s or self.duplicate
            or self.reorder or self.outages
        )  # fmt: skip

    def down(self, t: float) -> bool:
        """True if vehicle time ``t`` is inside a scripted outage."""
        return any(a <= t < b for a, b in self.outages)


def _finite_nonneg(x: float) -> bool:
    return math.isfinite(x) and x >= 0


@dataclass
class ImpairmentStats:
    """What one direction did to its datagrams (counts)."""

    offered: int = 0
    lost: int = 0
    outage: int = 0
    duplicated: int = 0
    reordered: int = 0
    delivered: int = 0


class Impairment(Generic[T]):
    """One direction of an impaired link, on vehicle time; carries items ``T``."""

    def __init__(self, config: ImpairmentConfig, seed: int | None = None):
        self.config = config
        self.stats = ImpairmentStats()
        self._rng = random.Random(seed)
        self._queue: list[tuple[float, int, T]] = []
        self._order = 0
        self._held: tuple[float, T] | None = None

    def offer(self, t: float, data: T) -> None:
        """Hand over one datagram sent at vehicle time ``t`` [s]."""
        c, rng = self.config, self._rng
        self.stats.offered += 1
        if c.down(t):
            self.stats.outage += 1
            return
        if rng.random() < c.loss:
            self.stats.lost += 1
            return
        copies = 2 if rng.random() < c.duplicate else 1
        self.stats.duplicated += copies - 1
        arrivals = sorted(t + self._delay() for _ in range(copies))
        if self._held is not None:  # the held one goes right after this one
            held_t, held = self._held
            self._held = None
            self._schedule(arrivals[0], data)
            self._schedule(max(arrivals[0], held_t), held)
            rest = arrivals[1:]
        elif rng.random() < c.reorder:
            self.stats.reordered += 1
            self._held = (arrivals[0], data)
            rest = arrivals[1:]
        else:
            rest = arrivals
        for arrival in rest:
            self._schedule(arrival, data)

    def due(self, t: float) -> list[T]:
        """The datagrams that have arrived by vehicle time ``t``, in order."""
        if self._held is not None and t >= self._held[0] + REORDER_HOLD_S:
            held_t, held = self._held
            self._held = None
            self._schedule(held_t + REORDER_HOLD_S, held)
        out = []
        while self._queue and self._queue[0][0] <= t + 1e-12:
            arrival, _, data = heapq.heappop(self._queue)
            if self.config.down(arrival):
                self.stats.outage += 1
                continue
            out.append(data)
        self.stats.delivered += len(out)
        return out

    @property
    def pending(self) -> int:
        """Datagrams in flight (including a held-back one)."""
        return len(self._queue) + (self._held is not None)

    def _delay(self) -> float:
        c = self.config
        if not c.jitter_s:
            return c.latency_s
        return max(0.0, c.latency_s + self._rng.uniform(-c.jitter_s, c.jitter_s))

    def _schedule(self, arrival: float, data: T) -> None:
        heapq.heappush(self._queue, (arrival, self._order, data))
        self._order += 1
