"""The observer tuned to its source: the figures measured, and what they change."""

import dataclasses
import math

import numpy as np
import pytest

from offboard.guidance.estimation import ObserverParams, VelocityObserver
from offboard.guidance.source_tuning import (
    FixStatistics,
    measure_fixes,
    source_params,
    steady_velocity_std,
    tuned_params,
)

BASE = ObserverParams()


def source(rate_hz: float, latency_s: float, noise_m: float, seconds: float = 1.0):
    """Stamps, arrival times and positions of a source on a vehicle moving slowly."""
    rng = np.random.default_rng(4)
    t = np.arange(0.0, seconds, 1.0 / rate_hz) + 20.0
    truth = np.column_stack([0.3 * t, np.sin(t), 1.0 + 0.5 * t**2 / 20])
    return t, t + latency_s, truth + rng.normal(0.0, noise_m, truth.shape)


def test_rate_latency_and_spread_are_measured():
    stats = measure_fixes(*source(30.0, 0.045, 0.003, seconds=4.0))
    assert stats.count == 120
    assert stats.rate_hz == pytest.approx(30.0)
    assert stats.latency_s == pytest.approx(0.045) and stats.latency_max_s == (
        pytest.approx(0.045)
    )
    assert stats.spread_m == pytest.approx([0.003] * 3, rel=0.15)  # motion removed


def test_too_few_or_unordered_stamps_are_refused():
    t, received, p = source(50.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="2 stamps: expected >= 3 increasing"):
        measure_fixes(t[:2], received[:2], p[:2])
    with pytest.raises(ValueError, match="expected >= 3 increasing"):
        measure_fixes(t[::-1], received, p)


def test_the_steady_velocity_std_is_the_closed_form_of_a_fast_source():
    """At a high rate the discrete filter is the continuous one.

    ``P_vv = sqrt(2) q^(3/4) r^(1/4)`` with ``r = sigma^2 dt``.
    """
    params = dataclasses.replace(BASE, measurement_std=0.002)
    rate = 1000.0
    q, r = params.spectral_density, params.measurement_std**2 / rate
    closed = math.sqrt(math.sqrt(2) * q**0.75 * r**0.25)
    assert steady_velocity_std(params, rate) == pytest.approx(closed, rel=0.03)


def test_motion_capture_at_100_hz_keeps_the_defaults():
    """The thesis' source gets exactly the settings the observer always had."""
    stats = measure_fixes(*source(100.0, 0.01, 0.001))
    assert source_params(stats, measured_noise=False) == BASE


def test_a_slow_late_noisy_source_gets_its_own_settings():
    stats = FixStatistics(50, 10.0, 0.08, 0.09, np.array([0.002, 0.002, 0.006]))
    params = source_params(stats, measured_noise=True)
    assert params.measurement_std == 0.006  # the noisiest axis
    assert params.stale_after_s == pytest.approx(0.3)  # 3 intervals
    assert params.max_fix_delay_s == pytest.approx(0.18)  # twice the worst latency
    steady = steady_velocity_std(params, 10.0)
    assert steady > BASE.converged_velocity_std  # it would never converge ...
    assert params.converged_velocity_std == pytest.approx(1.5 * steady)  # ... it does
    quiet = FixStatistics(50, 50.0, 0.0, 0.0, np.zeros(3))
    assert source_params(quiet, measured_noise=True).measurement_std == 0.001


def test_a_source_late_by_its_measured_latency_is_fused_in_time():
    """10 Hz fixes 80 ms late: the defaults drop them, the tuned settings fuse them."""
    t, received, p = source(10.0, 0.08, 0.001, seconds=3.0)
    stats = measure_fixes(t, received, p)
    for params, fused in ((BASE, False), (tuned_params(stats, 0.001, BASE), True)):
        observer, dropped = VelocityObserver(params), 0
        pending = list(zip(received, t, p, strict=True))
        for tick in np.arange(t[0], t[-1], 0.01):  # the 100 Hz guidance loop
            while pending and pending[0][0] <= tick:
                _, stamp, position = pending.pop(0)
                dropped += not observer.update(stamp, position)
            observer.predict(max(tick, observer.t or tick), np.zeros(3))
        est = observer.estimate(observer.t)
        assert (dropped == 0) is fused, (params, dropped)
        assert (not est.stale) is fused
