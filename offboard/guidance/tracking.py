"""Trajectory tracking: the thesis' PID-plus-feedforward controller (§3.4).

Frame: the planner's world frame, x and y horizontal, z up, gravity
``g = (0, 0, -9.81)`` m/s^2. The controller's output ``U`` is the commanded
specific force (thrust per unit mass, m/s^2) in the world frame, the
quantity the planner calls ``u``: the vehicle's acceleration is ``U + g``
and its total thrust is ``mass * |U|`` along the body z axis.

    U = Kp e_p + Kd e_v + Ki e_i + U_ff,   e = reference - estimate,

with ``e_i`` the time integral of ``e_p`` and ``U_ff`` the plan's ``u`` at
the same time. The thesis writes ``e = estimate - desired`` and folds the
sign into its gains; here the gains are positive and the error points from
the vehicle to the reference, so a reference to +x gives +U_x.

The output is limited to the vehicle's envelope (`Envelope.limit`), the
constraints the planner itself respects, so the vehicle is never asked for
what it cannot do: ``rho1 <= |U| <= rho2`` and ``U`` inside the pointing cone
``U_z >= |U| cos(tilt_max)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from offboard.mission.model import VehicleLimits

FloatArray = NDArray[np.float64]

IntegralAxes = Literal["z", "all"]
"""Which axes integrate the position error: the thesis' ``"z"`` or ``"all"``."""

_SATURATION_TOL = 1e-9
"""Largest change by `Envelope.limit` still reported as unsaturated, m/s^2."""


def _vec3(value: ArrayLike, name: str) -> FloatArray:
    """Return ``value`` as a finite float array of shape (3,), or raise.

    Raises:
        ValueError: If the shape is not (3,) or a component is not finite;
            the message names the argument.
    """
    arr = np.array(value, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name} needs shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {arr.tolist()}: expected finite values")
    return arr


def _frozen(value: ArrayLike, name: str) -> FloatArray:
    """Return a read-only (3,) copy of ``value`` (see `_vec3`)."""
    arr = _vec3(value, name)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class TrackingGains:
    """Gains of ``U = Kp e_p + Kd e_v + Ki e_i + U_ff``, per world axis.

    The defaults were tuned in the SITL on Tables 4.2 and 4.3 with the 2014
    profile (whose attitude loop rises in 0.43 s with 10 % overshoot; t50
    0.19 s), flying plans limited to ``jerk_max = 7`` m/s^3 with the
    feed-forward led by 0.25 s horizontally and 0.05 s vertically
    (`offboard.flight_plan`). Horizontally ``kp = 6``, ``kd = 6`` (``omega
    = 2.45`` rad/s, ``zeta = 1.22``); ``kp = 8`` rang after 4.3's final
    braking and ``kp = 12``, ``kd = 8`` fought the attitude loop's lag.
    Vertically the collective thrust acts directly (motor lag ~0.03 s):
    ``kp = 10``, ``kd = 6`` (``omega = 3.2``, ``zeta = 0.95``). The z
    integral, ``ki = 4``, is read as a thrust efficiency
    (`offboard.guidance.step`): it takes out a 5 % thrust-map error within the
    take-off (``ki = 1.5`` left 4 cm RMS on 4.2 with that error, ``ki = 4``
    1.5 cm, ``ki = 8`` no better). The horizontal ``ki = 1.0`` is used only
    with ``integral_axes = "all"``. ``integral_limit = 2.0`` m/s^2, about 20
    % of gravity, covers a 20 % thrust-map error and at most ~11 degrees of
    tilt.

    Attributes:
        kp: position gains, 1/s^2, (3,), world x, y, z.
        kd: velocity gains, 1/s, (3,).
        ki: integral gains, 1/s^3, (3,); only z is used unless
            ``integral_axes == "all"``.
        integral_axes: ``"z"`` (the thesis: the integral acts on z only) or
            ``"all"``.
        integral_limit: largest magnitude of the integral's contribution
            ``Ki e_i`` on each axis, m/s^2 (>= 0).
    """

    kp: FloatArray = field(default_factory=lambda: np.array([6.0, 6.0, 10.0]))
    kd: FloatArray = field(default_factory=lambda: np.array([6.0, 6.0, 6.0]))
    ki: FloatArray = field(default_factory=lambda: np.array([1.0, 1.0, 4.0]))
    integral_axes: IntegralAxes = "z"
    integral_limit: float = 2.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "ki"):
            arr = _frozen(getattr(self, name), name)
            if np.any(arr < 0):
                raise ValueError(f"{name} = {arr.tolist()}: expected gains >= 0")
            object.__setattr__(self, name, arr)
        if self.integral_axes not in ("z", "all"):
            raise ValueError(
                f"integral_axes = {self.integral_axes!r}: expected 'z' or 'all'"
            )
        if not (math.isfinite(self.integral_limit) and self.integral_limit >= 0):
            raise ValueError(
                f"integral_limit = {self.integral_limit!r}: expected >= 0 m/s^2"
            )

    @property
    def ki_active(self) -> FloatArray:
        """The integral gains actually applied, 1/s^3, (3,): zero off-axis."""
        if self.integral_axes == "all":
            return self.ki.copy()
        return np.array([0.0, 0.0, self.ki[2]])


@dataclass(frozen=True)
class Envelope:
    """What the vehicle can deliver, as bounds on ``U`` (world, m/s^2).

    Attributes:
        rho1: smallest ``|U|``, m/s^2 (> 0): the thrust the motors hold at
            minimum, per mass.
        rho2: largest ``|U|``, m/s^2 (> rho1).
        tilt_max: half-angle of the pointing cone about world +z, rad, in
            (0, pi/2): ``U_z >= |U| cos(tilt_max)``.
    """

    rho1: float
    rho2: float
    tilt_max: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rho1) and self.rho1 > 0):
            raise ValueError(f"rho1 = {self.rho1!r}: expected > 0 m/s^2")
        if not (math.isfinite(self.rho2) and self.rho2 > self.rho1):
            raise ValueError(f"rho2 = {self.rho2!r}: expected > rho1 = {self.rho1}")
        if not 0 < self.tilt_max < math.pi / 2:
            raise ValueError(f"tilt_max = {self.tilt_max!r}: expected in (0, pi/2)")

    @classmethod
    def from_limits(cls, limits: VehicleLimits) -> Envelope:
        """The envelope of a mission's vehicle.

        Args:
            limits: Mass (kg), thrust bounds (N) and tilt limit (rad).

        Returns:
            ``Envelope(thrust_min / mass, thrust_max / mass, tilt_max)``.
        """
        return cls(rho1=limits.rho1, rho2=limits.rho2, tilt_max=limits.tilt_max)

    def contains(self, u_world: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``U`` satisfies all three bounds to within ``tol``.

        Args:
            u_world: ``U``, world frame, m/s^2, (3,).
            tol: slack on each bound, m/s^2.

        Returns:
            ``rho1 <= |U| <= rho2`` and ``U_z >= |U| cos(tilt_max)``, each
            to within ``tol``.
        """
        u = _vec3(u_world, "u_world")
        norm = float(np.linalg.norm(u))
        return (
            self.rho1 - tol <= norm <= self.rho2 + tol
            and u[2] >= norm * math.cos(self.tilt_max) - tol
        )

    def limit(self, u_world: ArrayLike) -> FloatArray:
        """Bring ``U`` into the envelope, vertical component first.

        Altitude authority comes first, as in the planner's thrust cone: the
        vertical component is kept where possible and the horizontal part
        gives way.

        1. Clamp ``U_z`` to ``[rho1 cos(tilt_max), rho2]``, exactly the range
           of ``U_z`` over the envelope.
        2. Shrink the horizontal part ``h`` along its own direction to
           ``|h| <= min(U_z tan(tilt_max), sqrt(rho2^2 - U_z^2))``, the cone
           and the ``rho2`` ball at that ``U_z``. At fixed ``U_z`` this is
           the closest feasible horizontal vector: the azimuth is kept.
        3. If then ``|U| < rho1`` (only possible when ``U_z < rho1``), scale
           ``U`` up along its own direction to ``|U| = rho1``. Scaling keeps
           the cone (a cone is scale-invariant) and the ball (``rho1 <
           rho2``), and it is continuous: after step 1 ``U_z > 0``, so ``U``
           is never zero. A straight-down demand becomes ``(0, 0, rho1)``:
           the least thrust the motors hold, not zero.

        The map is continuous, the identity on the envelope, and keeps the
        horizontal direction of ``U`` unless the vertical component
        saturates at ``rho2`` (then ``U = (0, 0, rho2)``, all thrust to
        altitude).

        Args:
            u_world: ``U``, world frame, m/s^2, (3,).

        Returns:
            The limited ``U``, world frame, m/s^2, (3,), a new array.

        Raises:
            ValueError: If ``u_world`` is not a finite (3,) vector.
        """
        u = _vec3(u_world, "u_world")
        cos_tilt = math.cos(self.tilt_max)
        uz = min(max(float(u[2]), self.rho1 * cos_tilt), self.rho2)
        h = u[:2]
        h_norm = float(np.linalg.norm(h))
        h_max = min(
            uz * math.tan(self.tilt_max), math.sqrt(max(self.rho2**2 - uz**2, 0.0))
        )
        if h_norm > h_max:
            h = h * (h_max / h_norm)
        out = np.array([h[0], h[1], uz])
        norm = float(np.linalg.norm(out))
        if norm < self.rho1:
            out *= self.rho1 / norm
        return out


@dataclass(frozen=True, eq=False)
class TrackingCommand:
    """One output of the tracking controller.

    Attributes:
        u_world: commanded specific force ``U``, world frame, m/s^2, (3,),
            inside the envelope.
        e_pos: position error, reference - estimate, world frame, m, (3,).
        e_vel: velocity error, reference - estimate, world frame, m/s, (3,).
        saturated: whether the envelope changed the command.
        integral: the integral term's contribution ``Ki e_i`` after this
            update, world frame, m/s^2, (3,).
    """

    u_world: FloatArray
    e_pos: FloatArray
    e_vel: FloatArray
    saturated: bool
    integral: FloatArray

    def __post_init__(self) -> None:
        for name in ("u_world", "e_pos", "e_vel", "integral"):
            object.__setattr__(self, name, _frozen(getattr(self, name), name))


class TrackingController:
    """PID plus feedforward on the world position, limited to the envelope.

    The only state is the integral term and the time of the previous update;
    `update` is deterministic in its arguments and that state.

    Integration: on each update after the first, ``Ki e_p dt`` is added
    (backward rectangle, ``dt`` from successive ``t``, so the rate may
    vary), then each axis is clamped to ``+-integral_limit``. Anti-windup by
    conditional integration: if the command saturates, an axis whose
    increment points the same way as the excess ``U_raw - U_limited`` (so it
    would deepen the saturation) keeps its previous value; increments that
    reduce the saturation are accepted.

    Args:
        gains: the PID gains.
        envelope: the vehicle's bounds on ``U``.
    """

    def __init__(
        self,
        gains: TrackingGains,
        envelope: Envelope,
        lag_s: ArrayLike = (0.0, 0.0, 0.0),
    ) -> None:
        self._gains = gains
        self._envelope = envelope
        self._ki = gains.ki_active
        self._integral = np.zeros(3)
        self._t_prev: float | None = None
        self._lead = LeadFilter(lag_s)
        self.lag_s = np.array(lag_s, dtype=float)
        """The lags the feedback is led by, s, world x, y, z."""

    @property
    def gains(self) -> TrackingGains:
        """The PID gains (fixed for the controller's life)."""
        return self._gains

    @property
    def envelope(self) -> Envelope:
        """The vehicle's bounds on ``U``."""
        return self._envelope

    @property
    def integral(self) -> FloatArray:
        """The integral term's contribution ``Ki e_i`` now, world, m/s^2, (3,)."""
        return self._integral.copy()

    def reset(self) -> None:
        """Forget the integral and the previous time (the next update is a first)."""
        self._integral = np.zeros(3)
        self._t_prev = None
        self._lead.reset()

    def shift_integral(self, delta: ArrayLike) -> None:
        """Add ``delta`` (m/s^2, world, (3,)) to the integral, within its limit.

        A bumpless hand-over: a model term taking over what the integral had
        learned (`Guidance.step`, the battery's first voltage in flight).
        """
        limit = self._gains.integral_limit
        self._integral = np.clip(self._integral + _vec3(delta, "delta"), -limit, limit)

    def raise_integral(self, t: float, rate: ArrayLike) -> None:
        """Raise the integral at ``rate`` (m/s^2 per s, world, (3,)), to its limit.

        Over the time since the previous update or raise: what the integral
        would learn from an error the vehicle cannot show yet (a vehicle on
        the ground short of thrust: `Guidance.spool_up`).
        """
        if self._t_prev is not None and t > self._t_prev:
            limit = self._gains.integral_limit
            step = _vec3(rate, "rate") * (t - self._t_prev)
            self._integral = np.clip(self._integral + step, -limit, limit)
        self._t_prev = t

    def update(
        self,
        t: float,
        ref_pos: ArrayLike,
        ref_vel: ArrayLike,
        ref_u: ArrayLike,
        est_pos: ArrayLike,
        est_vel: ArrayLike,
    ) -> TrackingCommand:
        """Compute the command at time ``t``.

        Args:
            t: time, s; never less than the previous update's.
            ref_pos: reference position, world, m, (3,).
            ref_vel: reference velocity, world, m/s, (3,).
            ref_u: the plan's ``u`` at ``t`` (the feedforward ``U_ff``),
                world, m/s^2, (3,).
            est_pos: estimated position, world, m, (3,).
            est_vel: estimated velocity, world, m/s, (3,).

        Returns:
            The limited command, the errors and the integral contribution.

        Raises:
            ValueError: If ``t`` is not finite or goes backwards, or a vector
                is not a finite (3,) array.
        """
        if not math.isfinite(t):
            raise ValueError(f"t = {t!r}: expected a finite time in s")
        if self._t_prev is not None and t < self._t_prev:
            raise ValueError(f"t = {t!r} s: before the previous update {self._t_prev}")
        e_pos = _vec3(ref_pos, "ref_pos") - _vec3(est_pos, "est_pos")
        e_vel = _vec3(ref_vel, "ref_vel") - _vec3(est_vel, "est_vel")
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        feedback = self._lead.step(self._gains.kp * e_pos + self._gains.kd * e_vel, dt)
        base = feedback + _vec3(ref_u, "ref_u")
        limit = self._gains.integral_limit
        candidate = np.clip(self._integral + self._ki * e_pos * dt, -limit, limit)
        raw = base + candidate
        u = self._envelope.limit(raw)
        excess = raw - u
        if np.linalg.norm(excess) > _SATURATION_TOL:
            deepens = (candidate - self._integral) * excess > 0.0
            candidate = np.where(deepens, self._integral, candidate)
            raw = base + candidate
            u = self._envelope.limit(raw)
        self._integral = candidate
        self._t_prev = t
        return TrackingCommand(
            u_world=u,
            e_pos=e_pos,
            e_vel=e_vel,
            saturated=bool(np.linalg.norm(raw - u) > _SATURATION_TOL),
            integral=candidate,
        )


LEAD_RATIO = 0.3
"""The lead filter's pole over its zero: ``(tau s + 1) / (LEAD_RATIO tau s + 1)``."""


class LeadFilter:
    """``(tau s + 1) / (LEAD_RATIO tau s + 1)`` per axis: the feedback ahead of a lag.

    The vehicle turns its thrust vector with a lag ``tau`` (its attitude
    loop's 63 % time, `offboard.vehicle.model.VehicleModel.attitude_lag_s`);
    the position feedback, passed through this filter, cancels that lag's
    first-order part and leaves one ``LEAD_RATIO`` times as long: the phase
    the feedback loses to the vehicle at its crossover is given back.
    Backward-Euler in the time step (variable rates are fine). ``tau = 0``
    on an axis passes it through.

    Args:
        lag_s: ``tau`` per world axis, s, (3,), >= 0.
    """

    def __init__(self, lag_s: ArrayLike) -> None:
        tau = _vec3(lag_s, "lag_s")
        if np.any(tau < 0):
            raise ValueError(f"lag_s = {tau.tolist()}: expected lags >= 0 s")
        self._tau = tau
        self._x: FloatArray | None = None
        self._y = np.zeros(3)

    def reset(self) -> None:
        """Forget the filter's state (the next input passes through)."""
        self._x = None

    def step(self, x: FloatArray, dt: float) -> FloatArray:
        """The filtered value of ``x`` after ``dt`` s (the first call passes ``x``)."""
        if self._x is None or dt <= 0.0:
            if self._x is None:
                self._y = x.copy()
            self._x = x.copy()
            return self._y.copy()
        pole = LEAD_RATIO * self._tau
        y = (pole * self._y + self._tau * (x - self._x) + x * dt) / (pole + dt)
        self._x, self._y = x.copy(), y
        return y.copy()
