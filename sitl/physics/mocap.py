"""Motion-capture emulation: position-only samples with noise, latency, dropouts.

The thesis flew under a Vicon system (up to 500 Hz, about 1 mm noise).
Here a sample of the true world position is taken every ``1 / rate_hz`` s
of vehicle time, Gaussian noise of ``noise_m`` (per axis) is added, and the
sample is delivered ``latency_s`` later. A sample is lost with probability
``dropout_p``, and every sample taken inside a scripted outage window
``(start, end)`` is lost too (a marker occlusion or a camera dropout).
With ``enabled`` false there is no motion capture at all (``sitl
--no-mocap``): no sample is ever taken, as on a PX4 vehicle whose
guidance reads only the vehicle's own estimate (`sitl.physics.estimate`).
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class MocapConfig:
    """Motion-capture settings (SI: Hz, m, s)."""

    rate_hz: float = 100.0
    noise_m: float = 0.001
    latency_s: float = 0.0
    dropout_p: float = 0.0
    outages: tuple[tuple[float, float], ...] = ()
    enabled: bool = True

    def __post_init__(self) -> None:
        checks = [
            (0 < self.rate_hz <= 1000, "rate_hz", self.rate_hz, "0 < rate <= 1000 Hz"),
            (self.noise_m >= 0, "noise_m", self.noise_m, ">= 0 m"),
            (self.latency_s >= 0, "latency_s", self.latency_s, ">= 0 s"),
            (0 <= self.dropout_p < 1, "dropout_p", self.dropout_p, "0 <= p < 1"),
        ]
        for ok, name, value, expected in checks:
            if not ok:
                raise ValueError(f"mocap {name} = {value!r}: expected {expected}")


@dataclass(frozen=True)
class MocapSample:
    """One measurement: taken at ``t_sample`` (vehicle s), world position (m)."""

    t_sample: float
    position_world: tuple[float, float, float]


class Mocap:
    """Samples the true position on schedule; `poll` returns what has arrived."""

    def __init__(self, config: MocapConfig, seed: int | None = None):
        self.config = config
        self._rng = random.Random(seed)
        self._next_t = 0.0
        self._in_flight: deque[tuple[float, MocapSample]] = deque()
        self.taken = 0
        self.dropped = 0

    @property
    def next_sample_t(self) -> float:
        """Vehicle time of the next sample or delivery, s (inf: never)."""
        if not self.config.enabled:
            return math.inf
        if self._in_flight:
            return min(self._next_t, self._in_flight[0][0])
        return self._next_t

    def _lost(self, t: float) -> bool:
        in_outage = any(a <= t < b for a, b in self.config.outages)
        return in_outage or self._rng.random() < self.config.dropout_p

    def observe(self, t: float, position_world: tuple[float, float, float]) -> None:
        """Offer the true position at vehicle time ``t``; samples when due."""
        if not self.config.enabled or t + 1e-12 < self._next_t:
            return
        period = 1.0 / self.config.rate_hz
        self._next_t = max(self._next_t + period, t - period / 2)
        self.taken += 1
        if self._lost(t):
            self.dropped += 1
            return
        sigma = self.config.noise_m
        noisy = tuple(p + self._rng.gauss(0.0, sigma) for p in position_world)
        sample = MocapSample(t, noisy)  # type: ignore[arg-type]
        self._in_flight.append((t + self.config.latency_s, sample))

    def poll(self, t: float) -> list[MocapSample]:
        """Samples delivered by vehicle time ``t``, oldest first."""
        out = []
        while self._in_flight and self._in_flight[0][0] <= t + 1e-12:
            out.append(self._in_flight.popleft()[1])
        return out
