"""The observer tuned to its position source: measured rate, latency and spread.

`offboard.guidance.estimation.VelocityObserver` fuses stamped position
fixes of any rate (its gain is recomputed per step) and fixes up to
``max_fix_delay_s`` late. What it must be told of a source is measured
here from the source's first fixes, on the ground before take-off
(`measure_fixes`), and turned into its settings (`tuned_params`):

- **rate**: the median interval of the stamps. A fix older than three
  intervals marks the estimate stale (at least the default 0.1 s), so a
  slow source is not flagged between two of its fixes.
- **latency**: arrival (the vehicle clock when the fix came in) minus the
  fix's own stamp; fixes up to twice the largest latency measured are
  fused at their own time (at least the default 50 ms).
- **spread**: the position noise, from second differences of consecutive
  fixes, ``std(p[k+1] - 2 p[k] + p[k-1]) / sqrt(6)`` per axis (white noise
  of std s gives ``6 s^2``; a vehicle at rest or moving smoothly adds
  almost nothing: 1 m/s^2 over 20 ms is 0.4 mm). Motion capture is
  fused with the observer's setting, 1 mm (the thesis' Vicon, §3.3: the
  flights of the thesis stay as they were); a vehicle's own estimate with
  this spread, never less than that setting (`source_params`).
- **convergence**: the estimate counts as converged once the velocity
  std is below ``converged_velocity_std`` (default 5 cm/s); a noisy, slow
  source may never get there, so the bar is at least 1.5 times the
  velocity std the filter settles at for that noise and rate
  (`steady_velocity_std`, the discrete Riccati equation of one axis).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from offboard.guidance.estimation import ObserverParams, white_accel_q

STALE_INTERVALS = 3.0
"""A fix older than this many source intervals makes the estimate stale."""
DELAY_PER_LATENCY = 2.0
"""Fixes up to this many times the worst measured latency are fused in time."""
CONVERGED_MARGIN = 1.5
"""The convergence bar over the filter's own steady velocity std."""


@dataclass(frozen=True)
class FixStatistics:
    """What a position source's first fixes say of it.

    Attributes:
        count: fixes measured.
        rate_hz: fixes per vehicle second (1 / the median stamp interval).
        latency_s: median of arrival minus stamp, s (>= 0).
        latency_max_s: the largest of them, s (>= 0).
        spread_m: position noise per axis from second differences, m (3,).
    """

    count: int
    rate_hz: float
    latency_s: float
    latency_max_s: float
    spread_m: np.ndarray

    def to_json(self) -> dict[str, object]:
        """The figures as JSON values (the recording's metadata)."""
        return {
            "count": self.count,
            "rate_hz": self.rate_hz,
            "latency_s": self.latency_s,
            "latency_max_s": self.latency_max_s,
            "spread_m": [float(s) for s in self.spread_m],
        }


def measure_fixes(
    stamps_s: np.ndarray, received_s: np.ndarray, positions_world: np.ndarray
) -> FixStatistics:
    """The rate, latency and spread of one source's fixes.

    Args:
        stamps_s: the fixes' sample times, vehicle s, increasing (n,), n >= 3.
        received_s: the vehicle clock at their arrival, s (n,).
        positions_world: (n, 3), m.

    Returns:
        The statistics (latencies below zero, a clock read a little early,
        count as zero).

    Raises:
        ValueError: fewer than 3 fixes, or stamps that do not increase.
    """
    t = np.asarray(stamps_s, dtype=float)
    p = np.asarray(positions_world, dtype=float).reshape(-1, 3)
    intervals = np.diff(t)
    if len(t) < 3 or len(p) != len(t) or not np.all(intervals > 0):
        raise ValueError(
            f"measure_fixes: {len(t)} stamps: expected >= 3 increasing, one per fix"
        )
    latency = np.maximum(np.asarray(received_s, dtype=float) - t, 0.0)
    second = p[2:] - 2.0 * p[1:-1] + p[:-2]
    return FixStatistics(
        count=len(t),
        rate_hz=float(1.0 / np.median(intervals)),
        latency_s=float(np.median(latency)),
        latency_max_s=float(latency.max()),
        spread_m=np.sqrt(np.mean(second**2, axis=0) / 6.0),
    )


def steady_velocity_std(params: ObserverParams, rate_hz: float) -> float:
    """The velocity std one axis of the observer settles at, m/s.

    Args:
        params: its process noise and measurement noise.
        rate_hz: fixes per second (one update per fix).

    Returns:
        ``sqrt(P_vv)`` of the prior covariance at steady state.
    """
    dt = 1.0 / rate_hz
    F = np.array([[1.0, dt], [0.0, 1.0]])
    H = np.array([[1.0], [0.0]])
    q6 = white_accel_q(dt, params.spectral_density)
    Q = q6[np.ix_([0, 3], [0, 3])] + 1e-18 * np.eye(2)  # one axis: [p, v]
    R = np.array([[params.measurement_std**2]])
    P = solve_discrete_are(F.T, H, Q, R)
    return float(math.sqrt(P[1, 1]))


def tuned_params(
    stats: FixStatistics, measurement_std_m: float, base: ObserverParams
) -> ObserverParams:
    """``base`` with the source's noise, staleness, delay and convergence bar.

    Args:
        stats: the source measured (`measure_fixes`).
        measurement_std_m: the position noise to fuse with, m (> 0).
        base: the defaults (motion capture's), kept as lower bounds.

    Returns:
        The observer's settings for this source (the module docstring).
    """
    with_noise = dataclasses.replace(base, measurement_std=measurement_std_m)
    steady = steady_velocity_std(with_noise, stats.rate_hz)
    return dataclasses.replace(
        with_noise,
        stale_after_s=max(base.stale_after_s, STALE_INTERVALS / stats.rate_hz),
        max_fix_delay_s=max(
            base.max_fix_delay_s, DELAY_PER_LATENCY * stats.latency_max_s
        ),
        converged_velocity_std=max(
            base.converged_velocity_std, CONVERGED_MARGIN * steady
        ),
    )


def source_params(
    stats: FixStatistics,
    measured_noise: bool,
    base: ObserverParams | None = None,
) -> ObserverParams:
    """The observer's settings for a source measured by `measure_fixes`.

    Args:
        stats: the source's figures.
        measured_noise: fuse with the measured spread (the largest axis,
            at least the setting; a vehicle's own estimate), or with the
            setting ``base.measurement_std`` (motion capture).
        base: the settings to start from (default `ObserverParams()`).

    Returns:
        `tuned_params` with that measurement noise.
    """
    base = base or ObserverParams()
    std = base.measurement_std
    if measured_noise:
        std = max(std, float(np.max(stats.spread_m)))
    return tuned_params(stats, std, base)
