"""What the vehicle does to a setpoint that its model predicts: drag and estimator lean.

Two effects of a real Crazyflie that a point-mass plan does not have, each
predicted from the vehicle model (`offboard.vehicle.model.VehicleModel`)
and taken out of the command before it is sent, so the feedback is left
with what no model predicts:

- **Rotor drag** (Förster's ``F = -K (sum of rotor speeds) v_body``, linear
  in the velocity at hover rotor speed): the vehicle decelerates by
  ``drag_per_s * v`` (m/s^2, per axis). The plan's ``u`` is what the
  vehicle must accelerate with; the command adds the drag the planned
  velocity will meet (`drag_feedforward`).
- **Estimator lean** (crazyflie.md §14.4): the onboard attitude estimator
  (Mahony's filter) corrects its tilt toward the accelerometer's
  direction. In flight that is the specific force, body z (thrust is all a
  drag-free quadrotor's accelerometer feels), so the estimate is pulled
  toward level at ``k = tilt_correction_per_s`` (twoKp / 2) times its own
  tilt. The onboard loop holds the *estimate* at the commanded attitude,
  so with ``t_cmd`` the commanded tilt (the horizontal part of the unit
  thrust direction, world) the true tilt is ``t_cmd + lean`` with
  ``d lean / dt = k t_cmd``: a sustained acceleration leaves the vehicle
  tilted further than asked, by an angle that grows while it lasts and
  returns only as the vehicle tilts back. `EstimatorLean` integrates that
  model from the tilts it commanded and commands ``t_desired - lean``,
  so the true tilt is the one wanted. With ``k = 0`` it is the identity.

- **Ground effect** (Cheeseman-Bennett, `ground_effect_gain`): near the
  floor the rotors give more thrust for the same command; the command is
  divided by that gain, so a take-off starts at the ground's hover thrust
  and a landing does not float.

Frames: world, x and y horizontal, z up; small tilts (the model is first
order in the tilt, as is the lean itself).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from offboard.vehicle.model import VehicleModel
from protocol.frames import GRAVITY_M_S2

FloatArray = NDArray[np.float64]

LEAN_LIMIT = math.radians(10.0)
"""The largest lean the model predicts, rad (a bound on a first-order model)."""


def drag_feedforward(
    u_world: ArrayLike, vel_world: ArrayLike, drag_per_s: ArrayLike
) -> FloatArray:
    """The specific force that gives the planned acceleration against drag.

    Args:
        u_world: the plan's ``u`` (acceleration + gravity), world, m/s^2, (3,).
        vel_world: the planned velocity, world, m/s, (3,).
        drag_per_s: deceleration per unit velocity, 1/s, (3,) (0: no drag).

    Returns:
        ``u + drag_per_s * v``, world, m/s^2, (3,).
    """
    return np.asarray(u_world, float) + np.asarray(drag_per_s, float) * np.asarray(
        vel_world, float
    )


class EstimatorLean:
    """The onboard estimator's tilt error, predicted, and the command corrected for it.

    The estimator pulls its tilt ``t_est`` toward the one that makes the
    accelerometer's direction "up". In flight that direction is body z,
    tilted by the drag's specific force ``-c v`` and by the
    accelerometer's bias, so it pulls toward ``c v / g + t_ground``, where
    ``t_ground`` is the tilt the estimate settles at on level ground (the
    bias alone; `set_ground_tilt`, read from the vehicle's attitude before
    take-off). The onboard loop holds ``t_est`` at the command, so

        d lean / dt = k (t_cmd - c v / g - t_ground).

    Args:
        rate_per_s: ``k``, the estimator's tilt correction rate, 1/s (>= 0).
        drag_per_s: ``c``, the vehicle's horizontal drag per unit velocity,
            1/s (x, y).
    """

    def __init__(self, rate_per_s: float, drag_per_s: ArrayLike = (0.0, 0.0)) -> None:
        if not (math.isfinite(rate_per_s) and rate_per_s >= 0):
            raise ValueError(f"rate_per_s = {rate_per_s!r}: expected >= 0 1/s")
        self.rate_per_s = rate_per_s
        self._drag = np.asarray(drag_per_s, float)[:2] / GRAVITY_M_S2
        self._ground = np.zeros(2)
        self._lean = np.zeros(2)
        self._t_prev: float | None = None

    @property
    def lean(self) -> FloatArray:
        """The predicted true-minus-estimated tilt, world x and y, rad, (2,)."""
        return self._lean.copy()

    def set_ground_tilt(self, tilt_world: ArrayLike) -> None:
        """The estimate's tilt on level ground, world x and y (rad, (2,)); restarts."""
        tilt = np.asarray(tilt_world, float)
        if tilt.shape != (2,) or not np.all(np.isfinite(tilt)):
            raise ValueError(f"tilt_world = {tilt.tolist()}: expected 2 finite angles")
        self._ground = tilt
        self._lean = np.zeros(2)
        self._t_prev = None

    def correct(self, t: float, u_world: ArrayLike, vel_world: ArrayLike) -> FloatArray:
        """The command that gives the vehicle the thrust direction of ``u_world``.

        Args:
            t: vehicle time, s, not decreasing.
            u_world: the specific force wanted, world, m/s^2, (3,), ``u_z > 0``.
            vel_world: the vehicle's velocity, world, m/s, (3,).

        Returns:
            The same magnitude, its tilt less the predicted lean, world,
            m/s^2, (3,). The lean is then advanced (class docstring) over
            the time since the previous call.
        """
        u = np.asarray(u_world, float)
        if self.rate_per_s == 0.0:
            return u.copy()
        norm = float(np.linalg.norm(u))
        tilt_cmd = u[:2] / norm - self._lean
        h = float(np.linalg.norm(tilt_cmd))
        if h >= 1.0:  # keep a unit direction that points up
            tilt_cmd *= 0.999 / h
        out = norm * np.array([*tilt_cmd, math.sqrt(1.0 - float(tilt_cmd @ tilt_cmd))])
        dt = 0.0 if self._t_prev is None else max(t - self._t_prev, 0.0)
        self._t_prev = t
        pull = tilt_cmd - self._drag * np.asarray(vel_world, float)[:2] - self._ground
        lean = self._lean + self.rate_per_s * pull * dt
        size = float(np.linalg.norm(lean))
        if size > LEAN_LIMIT:
            lean *= LEAN_LIMIT / size
        self._lean = lean
        return out


def ground_effect_gain(height_m: float, rotor_radius_m: float) -> float:
    """Cheeseman-Bennett: thrust in ground effect over thrust out of it.

    ``1 / (1 - (R / 4 h)^2)`` with ``h`` the rotor plane's height above the
    ground, clamped at ``R / 2`` (the formula's pole is at ``R / 4``); 1 for
    ``R = 0`` (no model). crazyflie.md §14.8.
    """
    if rotor_radius_m <= 0.0:
        return 1.0
    h = max(height_m, 0.5 * rotor_radius_m)
    k = rotor_radius_m / (4.0 * h)
    return 1.0 / (1.0 - k * k)


def tilt_world_from_q_ned_frd(q_ned_frd: ArrayLike) -> FloatArray:
    """The horizontal part of the body's up axis, world x (East) and y (North), (2,).

    Args:
        q_ned_frd: attitude [w, x, y, z], body FRD into NED.
    """
    w, x, y, z = (float(c) for c in q_ned_frd)
    # third column of R(q): body FRD z (down) in NED; body up is its negative
    down_n = 2.0 * (x * z + w * y)
    down_e = 2.0 * (y * z - w * x)
    return np.array([-down_e, -down_n])


def lead_lags(vehicle: VehicleModel) -> tuple[float, float, float]:
    """The lags the feedback is led by, s, world x, y, z.

    The thrust direction follows the attitude loop (``attitude_lag_s``,
    horizontally); the thrust magnitude follows the motors
    (``thrust_lag_s``, vertically).
    """
    lag = vehicle.attitude_lag_s
    return (lag, lag, vehicle.thrust_lag_s)
