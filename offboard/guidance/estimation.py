"""Velocity estimation from motion-capture positions: a Kalman observer.

The thesis (§3.3) estimates the velocity of the lumped-mass model with a
discrete observer ``x(k+1) = A x(k) + B a(k) + L (y(k) - C x(k))``, where
``y`` is the Vicon position. `VelocityObserver` is that observer in its
Kalman form (a filterpy ``KalmanFilter``): the gain ``L`` is the Kalman
gain, recomputed every step, so that sample times may vary, samples may be
missing, and the covariance says how much to trust the estimate.

Model, per axis of the world frame (x, y horizontal, z up; m, m/s, s):
the state is ``[p, v]`` (6,), ordered ``[px, py, pz, vx, vy, vz]``, the
input is the vehicle's acceleration ``a = u + g`` (the specific force ``u``
the tracker commands plus gravity ``(0, 0, -9.81)`` m/s^2, see
`vehicle_accel_world`), held constant between calls (zero-order hold), and
the measurement is the position. Over a step of ``dt`` seconds the exact
zero-order hold gives ``A = [I dt I; 0 I]`` and ``B = [dt^2/2 I; dt I]``.
Whatever the commanded input misses (thrust-map error, attitude and motor
lag, drag, wind) is modelled as continuous white acceleration noise of
density ``accel_noise_density``, giving the standard discrete process
noise of a double integrator
``Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I]`` with ``q = density^2``.

Everything is pure: no I/O, no clock. Times are seconds of VEHICLE time
(the mocap sample stamps), passed in by the caller, and never go backwards.

Usage per guidance tick at vehicle time ``t`` (the order matters)::

    for fix in new_fixes:  # in time order, stamped with their sample time
        observer.update(fix.t, fix.position_world)
    est = observer.estimate(t)  # what the tracker uses; filter unchanged
    u = tracker(est)
    observer.predict(t, vehicle_accel_world(u))  # u is held from t on

Fixes are stamped with their sample time and may arrive late: the
observer keeps the inputs of the last ``max_fix_delay_s`` (default 50 ms)
unapplied, so a fix up to that late is fused at its own time, exactly as if
it had come on time. A fix older than that, or older than a fix already
fused, cannot be used without rewinding further; it is dropped as out of
order and counted (`Estimate.out_of_order`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter
from filterpy.kalman import predict as kf_predict

from offboard.model import zoh_matrices
from protocol.frames import GRAVITY_WORLD

_I3 = np.eye(3)
_Z3 = np.zeros((3, 3))
# Constant parts of Q, scaled by powers of dt in `white_accel_q` (cheaper
# than building the blocks every step).
_Q_PP = np.block([[_I3, _Z3], [_Z3, _Z3]])
_Q_PV = np.block([[_Z3, _I3], [_I3, _Z3]])
_Q_VV = np.block([[_Z3, _Z3], [_Z3, _I3]])
_CACHE_SIZE = 16  # step lengths whose (F, B, Q) are kept; a fixed rate needs few


@dataclass(frozen=True)
class ObserverParams:
    """Tuning of `VelocityObserver`.

    Attributes:
        accel_noise_density: white acceleration noise density of the
            model error, m/s^2/sqrt(Hz) (= m/s^1.5), per axis. 0.1 puts the
            observer's bandwidth near 5 Hz (``(q/r)^(1/4)`` = 32 rad/s with
            ``r = measurement_std^2 dt``) for 1 mm fixes at 100 Hz: a
            steady velocity std of 2 cm/s; on a 2 m/s^2 test trajectory
            the velocity RMS error is 1.05 cm/s with the true input and
            1.15 cm/s with an input 10 % off, no fix is gated out even
            with the input 50 % off, and 5 cm/s with no input at all.
            0.05 is smoother (0.6 cm/s) but gates out good fixes when the
            input is badly off; 0.2 doubles the noise. A constant input
            error ``b`` biases the velocity by about ``sqrt(2) b / 32``.
        measurement_std: motion-capture position noise, m, per axis
            (thesis §3.3: Vicon, millimetre level).
        gate_sigma: outlier gate on the Mahalanobis distance
            ``d = sqrt(y' S^-1 y)`` of the innovation ``y`` (3 degrees of
            freedom). A fix with ``d > gate_sigma`` is rejected. For
            Gaussian innovations ``d^2`` is chi-square with 3 dof:
            ``P(d > 5) = 1.5e-5``, one false rejection every 11 min at
            100 Hz, while a 5 cm jump (about 35 sigma of a 1.4 mm
            innovation) is rejected. ``math.inf`` disables the gate.
        reacquire_after: consecutive rejected fixes after which the filter
            re-initialises on the latest one (the position jumped for real,
            or a long outage left the estimate too far off for the gate).
            An isolated spike never reaches it; 10 fixes are 0.1 s at 100 Hz.
        max_fix_delay_s: how late a fix may arrive, s of vehicle time after
            the `VelocityObserver.predict` that passed its sample time, and
            still be fused at that sample time (exactly: the inputs of the
            last ``max_fix_delay_s`` are kept). Older fixes are dropped as
            out of order. 50 ms covers mocap processing plus link latency
            (a few ms to 20 ms) at 5 queued inputs of a 100 Hz loop.
        stale_after_s: age of the last accepted fix from which the estimate
            is flagged stale, s.
        converged_velocity_std: the estimate is flagged converged while the
            velocity std of every axis is below this, m/s.
        initial_velocity_std: velocity std of the first fix (velocity 0),
            m/s; 1 m/s covers a vehicle that is already moving.
        initial_position_std: position std of the first fix, m; ``None``
            means ``measurement_std`` (the fix is the only information).
    """

    accel_noise_density: float = 0.1
    measurement_std: float = 0.001
    gate_sigma: float = 5.0
    reacquire_after: int = 10
    max_fix_delay_s: float = 0.05
    stale_after_s: float = 0.1
    converged_velocity_std: float = 0.05
    initial_velocity_std: float = 1.0
    initial_position_std: float | None = None

    def __post_init__(self) -> None:
        checks = [
            (_finite_at_least(self.accel_noise_density, 0.0), "accel_noise_density",
             self.accel_noise_density, "a finite value >= 0 m/s^1.5"),
            (_finite_positive(self.measurement_std), "measurement_std",
             self.measurement_std, "a finite value > 0 m"),
            (self.gate_sigma > 0, "gate_sigma", self.gate_sigma,
             "> 0 (math.inf disables the gate)"),
            (isinstance(self.reacquire_after, int) and self.reacquire_after >= 1,
             "reacquire_after", self.reacquire_after, "an integer >= 1"),
            (_finite_at_least(self.max_fix_delay_s, 0.0), "max_fix_delay_s",
             self.max_fix_delay_s, "a finite value >= 0 s"),
            (_finite_positive(self.stale_after_s), "stale_after_s",
             self.stale_after_s, "a finite value > 0 s"),
            (_finite_positive(self.converged_velocity_std),
             "converged_velocity_std", self.converged_velocity_std,
             "a finite value > 0 m/s"),
            (_finite_positive(self.initial_velocity_std), "initial_velocity_std",
             self.initial_velocity_std, "a finite value > 0 m/s"),
            (self.initial_position_std is None
             or _finite_positive(self.initial_position_std),
             "initial_position_std", self.initial_position_std,
             "None or a finite value > 0 m"),
        ]  # fmt: skip
        for ok, name, value, expected in checks:
            if not ok:
                raise ValueError(
                    f"ObserverParams.{name} = {value!r}: expected {expected}"
                )

    @property
    def spectral_density(self) -> float:
        """Process noise spectral density ``q = accel_noise_density^2``, m^2/s^3."""
        return self.accel_noise_density**2

    @property
    def initial_position_var(self) -> float:
        """Position variance of the first fix, m^2."""
        std = self.measurement_std
        if self.initial_position_std is not None:
            std = self.initial_position_std
        return std**2


@dataclass(frozen=True)
class Estimate:
    """The observer's state at one time, world frame (x, y horizontal, z up).

    Attributes:
        t: time of the estimate, vehicle s.
        position_world: (3,), m.
        velocity_world: (3,), m/s.
        position_std: (3,) standard deviation per axis, m.
        velocity_std: (3,) standard deviation per axis, m/s.
        age_s: time since the last accepted fix, s.
        stale: ``age_s >= stale_after_s``: the estimate is dead reckoning.
        converged: every velocity std is below ``converged_velocity_std``.
        accepted: fixes fused so far (the first fix included).
        rejected: fixes refused by the outlier gate so far.
        out_of_order: fixes dropped because they were older than the filter.
        reacquisitions: re-initialisations after ``reacquire_after``
            consecutive rejections.
    """

    t: float
    position_world: np.ndarray
    velocity_world: np.ndarray
    position_std: np.ndarray
    velocity_std: np.ndarray
    age_s: float
    stale: bool
    converged: bool
    accepted: int
    rejected: int
    out_of_order: int = 0
    reacquisitions: int = 0

    def __post_init__(self) -> None:
        for name in (
            "position_world",
            "velocity_world",
            "position_std",
            "velocity_std",
        ):
            getattr(self, name).setflags(write=False)


def vehicle_accel_world(
    u_world: np.ndarray, gravity_world: np.ndarray = GRAVITY_WORLD
) -> np.ndarray:
    """The vehicle's acceleration ``a = u + g``, the observer's input.

    Args:
        u_world: commanded specific force (thrust over mass) (3,), world
            frame, m/s^2 (hover: ``(0, 0, 9.81)``).
        gravity_world: (3,), world frame, m/s^2.

    Returns:
        The acceleration (3,), world frame, m/s^2 (hover: zero).
    """
    return np.asarray(u_world, dtype=float) + gravity_world


def white_accel_q(dt: float, spectral_density: float) -> np.ndarray:
    """Discrete process noise of white acceleration noise over ``dt``.

    Args:
        dt: step, s (>= 0).
        spectral_density: ``q``, m^2/s^3.

    Returns:
        ``Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I]`` (6, 6), for the state
        ``[p, v]`` (filterpy's ``Q_continuous_white_noise(2, ...)``, laid out
        by derivative).
    """
    q_dt = spectral_density * dt
    return (q_dt * dt * dt / 3.0) * _Q_PP + (q_dt * dt / 2.0) * _Q_PV + q_dt * _Q_VV


class VelocityObserver:
    """Position fixes and acceleration inputs in; position and velocity out.

    See the module docstring for the model and the call order. The observer
    has a time, the latest time given to `predict`, `update` or
    `initialize`; `predict` and `estimate` must not go back before it. The
    Kalman filter itself lags up to ``max_fix_delay_s`` behind: inputs
    newer than that are kept in a short queue, so that a fix arriving late
    is still fused at its own sample time, exactly.
    """

    def __init__(self, params: ObserverParams | None = None) -> None:
        """Make an observer with no fix yet.

        Args:
            params: tuning; the defaults suit a Crazyflie under 1 mm, 100 Hz
                motion capture.
        """
        self.params = params if params is not None else ObserverParams()
        self._kf = KalmanFilter(dim_x=6, dim_z=3, dim_u=3)
        self._kf.H = np.hstack((_I3, _Z3))
        self._kf.R = self.params.measurement_std**2 * _I3
        self._gate_d2 = self.params.gate_sigma**2
        self._t: float | None = None  # latest time seen, s
        self._t_kf = -math.inf  # time of the filter's (x, P), s
        self._held = np.zeros((3, 1))  # input from _t_kf on, m/s^2
        self._pending: deque[tuple[float, np.ndarray]] = deque()
        self._initialized = False
        self._last_fix_t = -math.inf
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._consecutive_rejections = 0
        self.accepted = 0
        self.rejected = 0
        self.out_of_order = 0
        self.reacquisitions = 0

    @property
    def initialized(self) -> bool:
        """True once the first fix has been taken."""
        return self._initialized

    @property
    def t(self) -> float | None:
        """Observer time: the latest time given, vehicle s (``None`` at first)."""
        return self._t

    def initialize(self, t: float, position_world: np.ndarray) -> None:
        """Start (or restart) the filter on a fix: velocity 0, large variance.

        Args:
            t: time of the fix, vehicle s; not before the filter's own time
                (at most ``max_fix_delay_s`` behind the observer time).
            position_world: (3,), world frame, m.

        Raises:
            ValueError: ``t`` is too old, or the position is not a finite
                (3,) vector.
        """
        _check_finite(t, "initialize")
        z = _as_vector(position_world, "position_world")
        if t < self._t_kf:
            raise ValueError(
                f"VelocityObserver.initialize: t = {t!r} s is before the filter "
                f"time {self._t_kf!r} s"
            )
        self._commit(t)
        self._reset(t, z, np.zeros(3))
        self.accepted += 1

    def predict(self, t: float, accel_world: np.ndarray) -> None:
        """Advance to ``t`` with the input held so far, then hold ``accel_world``.

        Zero-order hold: the input given at one call acts from its time up
        to the next call. Before the first fix only the input is kept. A
        fix stamped later than the caller's clock moves the observer time
        ahead of it; pass ``max(t_now, observer.t)`` if that can happen.

        Args:
            t: vehicle s, not before the observer time.
            accel_world: the vehicle's acceleration ``u + g`` from ``t`` on
                (3,), world frame, m/s^2 (`vehicle_accel_world`).

        Raises:
            ValueError: ``t`` is before the observer time, or the input is
                not a finite (3,) vector.
        """
        self._check_time(t, "predict")
        accel = _as_vector(accel_world, "accel_world").reshape(3, 1)
        self._t = t
        if not self._initialized:
            self._held = accel
            return
        self._pending.append((t, accel))
        self._commit(t - self.params.max_fix_delay_s)

    def update(self, t: float, position_world: np.ndarray) -> bool:
        """Fuse one fix taken at ``t``, unless it is an outlier or out of order.

        The filter is first predicted to ``t`` with the inputs held up to
        then. The first fix initialises the filter. A fix older than the
        filter (more than ``max_fix_delay_s`` behind the latest `predict`,
        or older than a fix already fused) is dropped as out of order. A fix
        whose innovation is beyond the gate is rejected and counted; after
        ``reacquire_after`` consecutive rejections the filter restarts on
        the latest fix.

        Args:
            t: sample time of the fix, vehicle s.
            position_world: (3,), world frame, m.

        Returns:
            Whether the fix was used.

        Raises:
            ValueError: ``t`` is not finite, or the position is not a finite
                (3,) vector.
        """
        _check_finite(t, "update")
        z = _as_vector(position_world, "position_world")
        if not self._initialized:
            self.initialize(t, z)
            return True
        if t < self._t_kf:
            self.out_of_order += 1
            return False
        self._commit(t)
        self._advance_filter(t)
        self._t = max(self._t, t)
        kf = self._kf
        innovation = z - kf.x[:3, 0]
        s = kf.P[:3, :3] + kf.R
        if innovation @ np.linalg.solve(s, innovation) > self._gate_d2:
            return self._reject(t, z)
        kf.update(z.reshape(3, 1))
        self._consecutive_rejections = 0
        self._last_fix_t = t
        self.accepted += 1
        return True

    def estimate(self, t: float) -> Estimate:
        """The state predicted to ``t`` with the held inputs; nothing changes.

        Args:
            t: vehicle s, not before the observer time.

        Returns:
            The estimate at ``t`` with its standard deviations and flags.

        Raises:
            RuntimeError: no fix yet.
            ValueError: ``t`` is before the observer time.
        """
        if not self._initialized:
            raise RuntimeError("VelocityObserver.estimate: no position fix yet")
        self._check_time(t, "estimate")
        x, P = self._kf.x, self._kf.P
        t_x, held = self._t_kf, self._held
        for t_input, accel in self._pending:
            x, P = self._propagate(x, P, t_input - t_x, held)
            t_x, held = t_input, accel
        x, P = self._propagate(x, P, t - t_x, held)
        std = np.sqrt(np.diag(P))
        age = t - self._last_fix_t
        return Estimate(
            t=float(t),
            position_world=x[:3, 0].copy(),
            velocity_world=x[3:, 0].copy(),
            position_std=std[:3],
            velocity_std=std[3:],
            age_s=float(age),
            stale=bool(age >= self.params.stale_after_s),
            converged=bool(std[3:].max() < self.params.converged_velocity_std),
            accepted=self.accepted,
            rejected=self.rejected,
            out_of_order=self.out_of_order,
            reacquisitions=self.reacquisitions,
        )

    def _reject(self, t: float, z: np.ndarray) -> bool:
        """Count a gated-out fix, or restart on it after too many in a row."""
        self._consecutive_rejections += 1
        if self._consecutive_rejections < self.params.reacquire_after:
            self.rejected += 1
            return False
        self._reset(t, z, self._kf.x[3:, 0].copy())
        self.reacquisitions += 1
        self.accepted += 1
        return True

    def _reset(self, t: float, position: np.ndarray, velocity: np.ndarray) -> None:
        """Put the filter at ``t`` on a fix, with the initial covariance."""
        kf = self._kf
        kf.x = np.concatenate((position, velocity)).reshape(6, 1)
        kf.P = np.diag(
            [self.params.initial_position_var] * 3
            + [self.params.initial_velocity_std**2] * 3
        )
        self._t_kf = t
        self._t = t if self._t is None else max(self._t, t)
        self._last_fix_t = t
        self._consecutive_rejections = 0
        self._initialized = True

    def _commit(self, until: float) -> None:
        """Advance the filter through the queued inputs given at or before ``until``."""
        while self._pending and self._pending[0][0] <= until:
            t_input, accel = self._pending.popleft()
            self._advance_filter(t_input)
            self._held = accel

    def _advance_filter(self, t: float) -> None:
        """Predict the filter to ``t`` (>= its time) with the held input."""
        if t > self._t_kf:
            F, B, Q = self._matrices(t - self._t_kf)
            self._kf.predict(u=self._held, B=B, F=F, Q=Q)
            self._t_kf = t

    def _propagate(
        self, x: np.ndarray, P: np.ndarray, dt: float, accel: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(x, P)`` predicted ``dt`` s ahead under ``accel``, as new arrays."""
        if dt <= 0.0:
            return x, P
        F, B, Q = self._matrices(dt)
        return kf_predict(x, P, F=F, Q=Q, u=accel, B=B)

    def _matrices(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F, B, Q)`` for a step of ``dt`` s, cached by the exact ``dt``."""
        found = self._cache.get(dt)
        if found is None:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            F, B = zoh_matrices(dt)
            found = (F, B, white_accel_q(dt, self.params.spectral_density))
            self._cache[dt] = found
        return found

    def _check_time(self, t: float, call: str) -> None:
        """Raise if ``t`` is not finite or is before the observer time."""
        _check_finite(t, call)
        if self._t is not None and t < self._t:
            raise ValueError(
                f"VelocityObserver.{call}: t = {t!r} s is before the observer "
                f"time {self._t!r} s; vehicle time must not go backwards"
            )


def _check_finite(t: float, call: str) -> None:
    """Raise a ValueError naming ``call`` if the time ``t`` is not finite."""
    if not math.isfinite(t):
        raise ValueError(f"VelocityObserver.{call}: t = {t!r} s is not finite")


def _as_vector(value: np.ndarray, name: str) -> np.ndarray:
    """``value`` as a finite float (3,) vector, or a ValueError naming it."""
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name} = {value!r}: expected a finite (3,) vector")
    return v


def _finite_positive(value: float) -> bool:
    """True for a finite number > 0."""
    return isinstance(value, int | float) and math.isfinite(value) and value > 0


def _finite_at_least(value: float, low: float) -> bool:
    """True for a finite number >= ``low``."""
    return isinstance(value, int | float) and math.isfinite(value) and value >= low
