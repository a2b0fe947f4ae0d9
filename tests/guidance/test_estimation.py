"""The velocity observer: accuracy, dropouts, outliers, time handling, params."""

from dataclasses import dataclass

import numpy as np
import pytest
from filterpy.common import Q_continuous_white_noise
from scipy.linalg import expm

from offboard.guidance.estimation import (
    Estimate,
    ObserverParams,
    VelocityObserver,
    vehicle_accel_world,
    white_accel_q,
    zoh_matrices,
)

RATE_HZ = 100.0
NOISE_M = 0.001
AMPLITUDE = np.array([0.5, 0.5, 0.3])  # m
OMEGA = np.array([2.0, 1.5, 2.5])  # rad/s: up to 1 m/s, 2 m/s^2
PHASE = np.array([0.0, 1.0, 2.0])  # rad
CENTRE = np.array([0.0, 0.0, 1.0])  # m


def truth(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration (..., 3) of a smooth 3-D sinusoid."""
    arg = OMEGA * np.asarray(t, dtype=float)[..., None] + PHASE
    position = CENTRE + AMPLITUDE * np.sin(arg)
    velocity = AMPLITUDE * OMEGA * np.cos(arg)
    accel = -AMPLITUDE * OMEGA**2 * np.sin(arg)
    return position, velocity, accel


@dataclass(frozen=True)
class Flight:
    """What one simulated run recorded at every tick."""

    t: np.ndarray
    position_error: np.ndarray
    velocity_error: np.ndarray
    estimates: list[Estimate]
    used: np.ndarray
    observer: VelocityObserver

    def rms(self, error: np.ndarray, after_s: float = 1.0) -> float:
        """RMS over all axes of ``error`` after ``after_s``."""
        return float(np.sqrt(np.mean(error[self.t >= after_s] ** 2)))


def fly(
    t: np.ndarray,
    *,
    measured: np.ndarray | None = None,
    offsets: dict[int, np.ndarray] | None = None,
    input_scale: float = 1.0,
    params: ObserverParams | None = None,
    seed: int = 0,
) -> Flight:
    """Tick at the times ``t``: fuse the fix (if measured), estimate, predict.

    The input held from ``t_k`` is the true acceleration at ``t_k`` times
    ``input_scale``; fix ``k`` is the truth plus 1 mm noise plus
    ``offsets[k]``.
    """
    rng = np.random.default_rng(seed)
    position, velocity, accel = truth(t)
    fixes = position + rng.normal(0.0, NOISE_M, position.shape)
    for k, offset in (offsets or {}).items():
        fixes[k] += offset
    measured = np.ones(len(t), bool) if measured is None else measured
    observer = VelocityObserver(params)
    estimates, used = [], np.zeros(len(t), bool)
    for k, tk in enumerate(t):
        if measured[k]:
            used[k] = observer.update(tk, fixes[k])
        estimates.append(observer.estimate(tk))
        observer.predict(tk, input_scale * accel[k])
    return Flight(
        t=t,
        position_error=np.array([e.position_world for e in estimates]) - position,
        velocity_error=np.array([e.velocity_world for e in estimates]) - velocity,
        estimates=estimates,
        used=used,
        observer=observer,
    )


def ticks(seconds: float) -> np.ndarray:
    """Sample times at 100 Hz over ``seconds``, s."""
    return np.arange(round(seconds * RATE_HZ)) / RATE_HZ


def outage(t: np.ndarray, start: float, length: float) -> np.ndarray:
    """Measured-mask with no fixes in ``[start, start + length)``."""
    return ~((t >= start - 1e-9) & (t < start + length - 1e-9))


# --- model matrices -------------------------------------------------------


@pytest.mark.parametrize("dt", [0.0, 0.004, 0.01, 0.37])
def test_zoh_matrices_are_the_exact_discretisation(dt):
    """F and B equal expm of the continuous double integrator with held input."""
    m = np.zeros((9, 9))
    m[:3, 3:6] = np.eye(3)
    m[3:6, 6:] = np.eye(3)
    exact = expm(m * dt)
    F, B = zoh_matrices(dt)
    np.testing.assert_allclose(F, exact[:6, :6], atol=1e-14)
    np.testing.assert_allclose(B, exact[:6, 6:], atol=1e-14)


@pytest.mark.parametrize("dt", [0.004, 0.01, 0.37])
def test_process_noise_is_filterpys_continuous_white_noise(dt):
    """Q equals filterpy's discretised continuous white noise, [p, v] layout."""
    q = 0.013
    expected = Q_continuous_white_noise(
        2, dt=dt, spectral_density=q, block_size=3, order_by_dim=False
    )
    np.testing.assert_allclose(white_accel_q(dt, q), expected, rtol=1e-12)


def test_vehicle_accel_is_zero_at_hover():
    """The hover specific force gives zero acceleration (a = u + g)."""
    np.testing.assert_allclose(vehicle_accel_world(np.array([0, 0, 9.81])), 0.0)


def test_predict_is_the_exact_zero_order_hold():
    """From a fix at rest, held inputs give p0 + a t^2/2 per piece, exactly."""
    observer = VelocityObserver()
    p0 = np.array([1.0, -2.0, 0.5])
    a1, a2 = np.array([0.3, -0.1, 2.0]), np.array([-1.0, 0.0, 0.5])
    observer.initialize(0.0, p0)
    observer.predict(0.0, a1)  # a1 held from t = 0
    observer.predict(0.25, a2)  # advanced with a1, then a2 held
    observer.predict(0.6, a2)
    est = observer.estimate(1.0)
    p1, v1 = p0 + 0.5 * a1 * 0.25**2, a1 * 0.25
    np.testing.assert_allclose(est.velocity_world, v1 + a2 * 0.75, atol=1e-12)
    expected = p1 + v1 * 0.75 + 0.5 * a2 * 0.75**2
    np.testing.assert_allclose(est.position_world, expected, atol=1e-12)


def test_estimate_does_not_change_the_filter():
    """estimate(t) twice gives the same answer, and later updates are unaffected."""
    t = ticks(0.5)
    a, b = VelocityObserver(), VelocityObserver()
    rng = np.random.default_rng(3)
    for tk in t:
        z = truth(tk)[0] + rng.normal(0, NOISE_M, 3)
        a.update(tk, z)
        b.update(tk, z)
        first, second = a.estimate(tk + 0.003), a.estimate(tk + 0.003)
        for e in (second, b.estimate(tk + 0.003)):
            np.testing.assert_array_equal(e.position_world, first.position_world)
            np.testing.assert_array_equal(e.velocity_world, first.velocity_world)
            np.testing.assert_array_equal(e.velocity_std, first.velocity_std)
    assert a.t == b.t == t[-1]


# --- the closed-form cross-check ----------------------------------------------


def test_zero_process_noise_equals_the_least_squares_line():
    """With zero process noise and constant velocity, the filter is the LS line."""
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.006, 0.014, 150))  # jittered 100 Hz
    v_true = np.array([0.8, -0.3, 0.1])
    fixes = np.array([1.0, 2.0, 0.5]) + np.outer(t, v_true)
    fixes += rng.normal(0.0, NOISE_M, fixes.shape)
    params = ObserverParams(
        accel_noise_density=0.0, initial_velocity_std=1e4, gate_sigma=np.inf
    )
    observer = VelocityObserver(params)
    for tk, z in zip(t, fixes, strict=True):
        assert observer.update(tk, z)
    est = observer.estimate(t[-1])
    slope, intercept = np.polyfit(t, fixes, 1)  # one line per axis
    np.testing.assert_allclose(est.velocity_world, slope, atol=1e-6)
    np.testing.assert_allclose(est.position_world, intercept + slope * t[-1], atol=1e-6)
    assert np.max(np.abs(est.velocity_world - slope)) < 1e-6
    assert np.max(np.abs(slope - v_true)) > 1e-4  # the fit is not just the truth


def test_covariance_is_consistent_with_the_model():
    """Truth driven by the modelled noise: normalised errors have unit variance."""
    rng = np.random.default_rng(11)
    params = ObserverParams()
    dt, steps = 0.01, 3000
    F, _ = zoh_matrices(dt)
    chol = np.linalg.cholesky(white_accel_q(dt, params.spectral_density))
    x = np.zeros(6)
    observer = VelocityObserver(params)
    normalised = []
    for k in range(steps):
        observer.update(k * dt, x[:3] + rng.normal(0.0, NOISE_M, 3))
        est = observer.estimate(k * dt)
        error = np.concatenate((est.position_world, est.velocity_world)) - x
        normalised.append(error / np.concatenate((est.position_std, est.velocity_std)))
        x = F @ x + chol @ rng.normal(size=6)
    variance = np.mean(np.array(normalised[200:]) ** 2, axis=0)
    np.testing.assert_allclose(variance, 1.0, rtol=0.15)


# --- accuracy on a smooth trajectory ------------------------------------------


def test_tracks_a_smooth_trajectory_with_the_true_input():
    """1 mm fixes at 100 Hz: velocity RMS < 2 cm/s, position RMS < 1 mm."""
    flight = fly(ticks(10.0))
    assert flight.rms(flight.velocity_error) < 0.015  # about 1.05 cm/s
    assert flight.rms(flight.position_error) < 0.7 * NOISE_M  # about 0.53 mm
    assert flight.observer.rejected == 0
    assert all(e.converged and not e.stale for e in flight.estimates[100:])


@pytest.mark.parametrize("input_scale", [1.1, 0.9])
def test_an_input_wrong_by_10_percent_costs_little(input_scale):
    """Acceleration input 10 % off: velocity RMS still < 2 cm/s, no rejections."""
    flight = fly(ticks(10.0), input_scale=input_scale)
    assert flight.rms(flight.velocity_error) < 0.02  # about 1.15 cm/s
    assert flight.rms(flight.position_error) < NOISE_M
    assert flight.observer.rejected == 0


def test_jittered_sample_times():
    """Sample intervals uniform in [5, 15] ms: the same bounds hold."""
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.005, 0.015, 1000))
    flight = fly(t)
    assert flight.rms(flight.velocity_error) < 0.015
    assert flight.rms(flight.position_error) < NOISE_M
    assert flight.observer.rejected == 0


def test_converges_from_a_bad_initial_guess():
    """Started at 1.1 m/s with v = 0 assumed: within 5 cm/s from 0.1 s on."""
    t = ticks(2.0)  # at t = 0 the sinusoid moves at (1.0, 0.41, -0.31) m/s
    flight = fly(t)
    speed_error = np.linalg.norm(flight.velocity_error, axis=1)
    assert speed_error[0] > 1.0
    assert not flight.estimates[0].converged
    settled = t >= 0.1
    assert np.max(speed_error[settled]) < 0.05  # about 4 cm/s
    assert flight.rms(flight.velocity_error, after_s=0.1) < 0.015
    first_converged = next(k for k, e in enumerate(flight.estimates) if e.converged)
    assert t[first_converged] < 0.1  # 0.03 s: three fixes
    assert all(e.converged for e in flight.estimates[first_converged:])


# --- dropouts -------------------------------------------------------------------


@pytest.mark.parametrize(("length", "stale_expected"), [(0.05, False), (0.2, True)])
def test_short_dropouts_are_predicted_through(length, stale_expected):
    """50 and 200 ms without fixes: error bounded, stale only past 0.1 s."""
    t = ticks(4.0)
    start = 2.0
    flight = fly(t, measured=outage(t, start, length))
    gap = (t >= start) & (t < start + length)
    stale = np.array([e.stale for e in flight.estimates])
    ages = np.array([e.age_s for e in flight.estimates])
    assert not stale[ages < 0.095].any() and stale[ages > 0.105].all()
    assert stale[gap].any() == stale_expected
    assert np.max(np.linalg.norm(flight.velocity_error[gap], axis=1)) < 0.03
    assert np.max(np.linalg.norm(flight.position_error[gap], axis=1)) < 0.01
    std = np.array([e.position_std[0] for e in flight.estimates])
    assert np.all(np.diff(std[gap]) > 0)  # the covariance grows
    back = np.argmax(t >= start + length)
    assert flight.used[back]
    assert not stale[back]
    assert flight.observer.rejected == 0


@pytest.mark.parametrize(("input_scale", "drift_m"), [(1.0, 0.05), (1.1, 0.2)])
def test_a_1_s_dropout_is_flagged_and_recovered(input_scale, drift_m):
    """1 s without fixes: stale, unconverged; the first fix back is taken."""
    t = ticks(5.0)
    start, length = 2.0, 1.0
    flight = fly(t, measured=outage(t, start, length), input_scale=input_scale)
    est = flight.estimates
    back = np.argmax(t >= start + length)
    assert est[back - 1].stale and est[back - 1].age_s == pytest.approx(1.0)
    assert not est[back - 1].converged
    assert np.linalg.norm(flight.position_error[back - 1]) < drift_m  # 2 / 13 cm
    assert flight.used[back] and not est[back].stale
    assert flight.observer.rejected == 0 and flight.observer.reacquisitions == 0
    recovered = t >= start + length + 0.1
    assert np.max(np.linalg.norm(flight.velocity_error[recovered], axis=1)) < 0.05
    assert flight.rms(flight.velocity_error, after_s=start + length + 0.1) < 0.015
    assert est[back + 10].converged


def test_the_gate_widens_during_an_outage():
    """A lasting 5 cm shift is refused in steady tracking but taken after 1 s out."""
    t = ticks(4.0)
    shift = np.array([0.05, 0.0, 0.0])
    steady = np.argmax(t >= 1.5)
    flight = fly(t, offsets={k: shift for k in range(steady, len(t))})
    assert not flight.used[steady]  # about 35 sigma
    back = np.argmax(t >= 3.0)
    after_outage = fly(
        t,
        measured=outage(t, 2.0, 1.0),
        offsets={k: shift for k in range(back, len(t))},
    )
    assert after_outage.estimates[back - 1].position_std[0] > 0.05
    assert after_outage.used[back:].all()
    assert after_outage.observer.rejected == 0


# --- outliers -------------------------------------------------------------------


def test_spikes_are_rejected_and_counted():
    """Isolated 0.5 m spikes are refused; the fixes around them keep flowing."""
    t = ticks(6.0)
    spikes = {k: np.array([0.0, 0.0, 0.5]) for k in (150, 151, 300, 420, 555)}
    flight = fly(t, offsets=spikes)
    assert flight.observer.rejected == len(spikes)
    assert not flight.used[list(spikes)].any()
    assert flight.used.sum() == len(t) - len(spikes)
    last = flight.estimates[-1]
    assert last.accepted == len(t) - len(spikes)
    assert last.accepted + last.rejected == len(t)
    assert flight.rms(flight.velocity_error) < 0.015
    assert not any(e.stale for e in flight.estimates)


def test_a_persistent_jump_is_reacquired():
    """A lasting 0.5 m jump: rejected reacquire_after - 1 times, then taken."""
    t = ticks(3.0)
    jump = np.argmax(t >= 1.5)
    offset = np.array([0.5, 0.0, 0.0])
    flight = fly(t, offsets={k: offset for k in range(jump, len(t))})
    n = ObserverParams().reacquire_after
    assert not flight.used[jump : jump + n - 1].any()
    assert flight.used[jump + n - 1 :].all()
    assert flight.observer.reacquisitions == 1
    assert flight.observer.rejected == n - 1  # the n-th restarts the filter
    settled = t >= t[jump + n] + 0.5
    assert np.max(np.abs(flight.position_error[settled] - offset)) < 0.003


# --- time and calls ---------------------------------------------------------------


def test_time_going_backwards_raises_naming_both_times():
    """An earlier time is refused by predict and estimate, naming both times."""
    observer = VelocityObserver()
    observer.initialize(1.0, np.zeros(3))
    observer.predict(1.25, np.zeros(3))
    with pytest.raises(ValueError, match=r"predict: t = 1.2 s .* observer time 1.25 s"):
        observer.predict(1.2, np.zeros(3))
    with pytest.raises(ValueError, match=r"estimate: t = 1.0 s .* 1.25 s"):
        observer.estimate(1.0)


def test_late_fixes_are_fused_exactly_at_their_sample_time():
    """Fixes arriving 30 ms late give the same estimates as fixes on time."""
    t = ticks(0.5)  # short: the filter forgets early differences within seconds
    rng = np.random.default_rng(2)
    position, _, accel = truth(t)
    fixes = position + rng.normal(0.0, NOISE_M, position.shape)
    on_time, late = VelocityObserver(), VelocityObserver()
    on_time.initialize(t[0], fixes[0])
    late.initialize(t[0], fixes[0])
    delay = 3  # ticks of 10 ms, inside max_fix_delay_s = 50 ms
    for k, tk in enumerate(t):
        if k >= 1:
            on_time.update(tk, fixes[k])
        if k - delay >= 1:
            assert late.update(t[k - delay], fixes[k - delay])
        on_time.predict(tk, accel[k])
        late.predict(tk, accel[k])
    for k in range(len(t) - delay, len(t)):
        late.update(t[k], fixes[k])
    a, b = on_time.estimate(t[-1] + 0.005), late.estimate(t[-1] + 0.005)
    np.testing.assert_allclose(b.position_world, a.position_world, atol=1e-12)
    np.testing.assert_allclose(b.velocity_world, a.velocity_world, atol=1e-12)
    np.testing.assert_allclose(b.velocity_std, a.velocity_std, rtol=1e-9)
    assert b.out_of_order == 0 and b.accepted == a.accepted == len(t)


def test_too_old_fixes_are_dropped_as_out_of_order():
    """A fix older than max_fix_delay_s, or than a fused fix, is not used."""
    observer = VelocityObserver()
    observer.update(0.0, np.zeros(3))
    observer.predict(0.02, np.zeros(3))
    observer.predict(0.1, np.zeros(3))  # the filter commits up to 0.05 s
    before = observer.estimate(0.1)
    assert not observer.update(0.01, np.array([0.0, 0.0, 0.001]))
    assert observer.update(0.06, np.array([0.0, 0.0, 0.0001]))
    assert not observer.update(0.055, np.array([0.0, 0.0, 0.0001]))
    after = observer.estimate(0.1)
    assert after.out_of_order == 2 and after.rejected == 0 and after.accepted == 2
    assert observer.t == 0.1
    assert before.position_std[0] > after.position_std[0]
    with pytest.raises(ValueError, match=r"initialize: t = 0.03 s .* filter time"):
        observer.initialize(0.03, np.zeros(3))


def test_without_a_delay_window_any_older_fix_is_out_of_order():
    """max_fix_delay_s = 0: predict commits at once, so an older fix is dropped."""
    observer = VelocityObserver(ObserverParams(max_fix_delay_s=0.0))
    observer.update(0.0, np.zeros(3))
    observer.predict(0.02, np.zeros(3))
    assert not observer.update(0.019, np.zeros(3))
    assert observer.update(0.02, np.zeros(3))
    assert observer.estimate(0.02).out_of_order == 1


def test_non_finite_times_raise():
    """A NaN or infinite time is an error in every call."""
    observer = VelocityObserver()
    with pytest.raises(ValueError, match="update: t = nan s is not finite"):
        observer.update(float("nan"), np.zeros(3))
    observer.update(0.0, np.zeros(3))
    with pytest.raises(ValueError, match="predict: t = inf s is not finite"):
        observer.predict(float("inf"), np.zeros(3))
    with pytest.raises(ValueError, match="estimate: t = nan s"):
        observer.estimate(float("nan"))


def test_the_first_fix_initialises():
    """No estimate before a fix; the first update starts the filter at it."""
    observer = VelocityObserver()
    observer.predict(0.0, np.zeros(3))  # an input before any fix is kept
    with pytest.raises(RuntimeError, match="no position fix"):
        observer.estimate(0.0)
    assert observer.update(0.5, np.array([1.0, 2.0, 3.0]))
    est = observer.estimate(0.5)
    np.testing.assert_array_equal(est.position_world, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(est.velocity_world, 0.0)
    np.testing.assert_allclose(est.position_std, NOISE_M)
    np.testing.assert_allclose(est.velocity_std, 1.0)
    assert est.accepted == 1 and not est.converged and not est.stale
    with pytest.raises(ValueError):
        est.velocity_world[0] = 1.0  # read-only


@pytest.mark.parametrize(
    "bad", [np.array([0.0, np.nan, 0.0]), np.zeros(2), [[0.0, 0.0, 0.0]]]
)
def test_bad_vectors_raise(bad):
    """A non-finite or mis-shaped position or input is an error, not a fix."""
    observer = VelocityObserver()
    with pytest.raises(ValueError, match="position_world"):
        observer.update(0.0, bad)
    with pytest.raises(ValueError, match="accel_world"):
        observer.predict(0.0, bad)


# --- parameters -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("accel_noise_density", -0.1),
        ("accel_noise_density", np.inf),
        ("measurement_std", 0.0),
        ("measurement_std", np.nan),
        ("gate_sigma", 0.0),
        ("reacquire_after", 0),
        ("reacquire_after", 2.5),
        ("max_fix_delay_s", -0.01),
        ("stale_after_s", -1.0),
        ("converged_velocity_std", 0.0),
        ("initial_velocity_std", np.inf),
        ("initial_position_std", 0.0),
    ],
)
def test_bad_params_name_the_field(field, value):
    """Each invalid parameter raises a ValueError naming field and value."""
    with pytest.raises(ValueError, match=rf"ObserverParams\.{field} = .*expected"):
        ObserverParams(**{field: value})


def test_default_params_are_valid():
    """The defaults construct, and the initial position std is the fix's."""
    params = ObserverParams()
    assert params.initial_position_var == pytest.approx(NOISE_M**2)
    assert params.spectral_density == pytest.approx(0.01)
