"""What a flight did, accumulated tick by tick, and the summary it ends with."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from offboard.outcome import Outcome


@dataclass
class ErrorStats:
    """Running RMS and max of a position error (m)."""

    n: int = 0
    sum_sq: float = 0.0
    max: float = 0.0

    def add(self, error_m: float) -> None:
        """One sample."""
        self.n += 1
        self.sum_sq += error_m * error_m
        self.max = max(self.max, error_m)

    @property
    def rms(self) -> float:
        """Root mean square, m (NaN before the first sample)."""
        return math.sqrt(self.sum_sq / self.n) if self.n else math.nan


@dataclass
class LoopStats:
    """Timing of the setpoint loop, in vehicle time."""

    ticks: int = 0
    overruns: int = 0
    late_s: list[float] = field(default_factory=list)
    sent_t: list[float] = field(default_factory=list)
    cost_s: list[float] = field(default_factory=list)

    def add(self, scheduled_t: float, sent_t: float, cost_s: float, period: float):
        """One tick: when it was due, when it went out (vehicle s), its wall cost."""
        self.ticks += 1
        self.late_s.append(sent_t - scheduled_t)
        self.sent_t.append(sent_t)
        self.cost_s.append(cost_s)
        if sent_t - scheduled_t > period:
            self.overruns += 1

    def summary(self) -> dict[str, float]:
        """Achieved rate (Hz), jitter (std of the send interval, ms), lateness."""
        if len(self.sent_t) < 2:
            return {"ticks": float(self.ticks)}
        intervals = np.diff(self.sent_t)
        span = self.sent_t[-1] - self.sent_t[0]
        return {
            "ticks": float(self.ticks),
            "rate_hz": (len(self.sent_t) - 1) / span if span > 0 else math.nan,
            "jitter_ms": 1e3 * float(np.std(intervals)),
            "late_mean_ms": 1e3 * float(np.mean(self.late_s)),
            "late_max_ms": 1e3 * float(np.max(self.late_s)),
            "overruns": float(self.overruns),
            "tick_cost_median_ms": 1e3 * float(np.median(self.cost_s)),
        }


@dataclass
class FlightLog:
    """Everything the summary needs, filled in as the flight goes."""

    mission: str
    profile: str
    mission_error: ErrorStats = field(default_factory=ErrorStats)
    flight_error: ErrorStats = field(default_factory=ErrorStats)
    loop: LoopStats = field(default_factory=LoopStats)
    fuel_used: float = 0.0
    fuel_planned: float = math.nan
    final_error_m: float = math.nan
    arrival_error_m: float = math.nan
    armed_t: float | None = None
    disarmed_t: float | None = None
    reason: str = ""
    segments: list[str] = field(default_factory=list)

    def summary(self, outcome: Outcome) -> dict[str, object]:
        """The flight summary, JSON-ready."""
        flight_time = math.nan
        if self.armed_t is not None:
            end = self.disarmed_t if self.disarmed_t is not None else math.nan
            flight_time = end - self.armed_t
        return {
            "outcome": outcome.value,
            "reason": self.reason,
            "mission": self.mission,
            "profile": self.profile,
            "flight_time_s": flight_time,
            "tracking_rms_m": self.mission_error.rms,
            "tracking_max_m": self.mission_error.max,
            "flight_rms_m": self.flight_error.rms,
            "flight_max_m": self.flight_error.max,
            "final_error_m": self.final_error_m,
            "arrival_error_m": self.arrival_error_m,
            "fuel_used": self.fuel_used,
            "fuel_planned": self.fuel_planned,
            "segments": list(self.segments),
            "loop": self.loop.summary(),
        }
