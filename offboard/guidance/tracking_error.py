"""Running statistics of a tracking error: RMS and max, one sample at a time."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class ErrorStats:
    """Running RMS and max of a position error (m)."""

    n: int = 0
    sum_sq: float = 0.0
    max: float = 0.0

    def add(self, error_m: float) -> None:
        """One sample, m."""
        self.n += 1
        self.sum_sq += error_m * error_m
        self.max = max(self.max, error_m)

    @property
    def rms(self) -> float:
        """Root mean square, m (NaN before the first sample)."""
        return math.sqrt(self.sum_sq / self.n) if self.n else math.nan
