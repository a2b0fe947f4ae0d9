"""Motion-capture emulation: rate, noise, latency, dropouts."""

import numpy as np
import pytest

from sitl.physics.mocap import Mocap, MocapConfig


def run(config: MocapConfig, seconds: float = 2.0, seed: int = 1):
    mocap = Mocap(config, seed=seed)
    got = []
    for k in range(int(seconds * 1000) + 1):
        t = k / 1000
        mocap.observe(t, (1.0, 2.0, 3.0))
        got += [(t, s) for s in mocap.poll(t)]
    return mocap, got


def test_rate_and_noise():
    """100 Hz samples with ~1 mm noise around the truth."""
    mocap, got = run(MocapConfig(rate_hz=100, noise_m=0.001), seconds=10)
    assert len(got) == pytest.approx(1000, abs=2)
    err = np.array([s.position_world for _, s in got]) - [1, 2, 3]
    assert np.std(err) == pytest.approx(0.001, rel=0.1)
    assert abs(np.mean(err)) < 2e-4
    gaps = np.diff([s.t_sample for _, s in got])
    assert np.allclose(gaps, 0.01, atol=1.5e-3)


def test_latency_delays_delivery():
    """A sample taken at t arrives at t + latency."""
    _, got = run(MocapConfig(latency_s=0.02, noise_m=0.0))
    delays = [t - s.t_sample for t, s in got]
    assert min(delays) == pytest.approx(0.02, abs=1e-9)
    assert max(delays) < 0.021


def test_scripted_outage_and_random_dropouts():
    """No samples inside an outage; random dropouts at the configured rate."""
    _, got = run(MocapConfig(outages=((0.5, 1.0),), noise_m=0.0))
    assert not [s for _, s in got if 0.5 <= s.t_sample < 1.0]
    assert [s for _, s in got if s.t_sample >= 1.0]
    mocap, got = run(MocapConfig(dropout_p=0.3), seconds=20)
    assert mocap.dropped / mocap.taken == pytest.approx(0.3, abs=0.03)


def test_bad_config_names_the_field():
    """Invalid settings are refused with the field, value and expectation."""
    with pytest.raises(ValueError, match="rate_hz = 0.*expected"):
        MocapConfig(rate_hz=0)
