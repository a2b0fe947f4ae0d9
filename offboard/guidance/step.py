"""One guidance step: reference + estimate -> an attitude and thrust setpoint.

Thesis chapter 3 in order: the tracking controller turns the errors
against the plan into the commanded specific force ``U`` (world, z up),
limited to the vehicle's envelope (`offboard.guidance.tracking`); ``U`` becomes an
attitude at the current yaw (eqs. 3.17, 3.20; `offboard.guidance.attitude`); the
total force ``m |U|`` becomes MAVLink's normalized thrust through the
vehicle's thrust model (`offboard.vehicle.thrust_model.ThrustModel`): a
Crazyflie's fitted map (eq. 3.11, `offboard.guidance.thrust_map`, to the
legacy command, then ``protocol.thrust``) or the linear fraction-of-hover
model of a PX4 vehicle. Pure: no I/O, time is passed in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from offboard.flight_plan import Reference
from offboard.guidance.attitude import AttitudeCommander, YawMode
from offboard.guidance.battery_sag import BatterySag
from offboard.guidance.estimation import Estimate
from offboard.guidance.tracking import Envelope, TrackingController, TrackingGains
from offboard.guidance.vehicle_compensation import (
    EstimatorLean,
    drag_feedforward,
    ground_effect_gain,
)
from offboard.mission.model import VehicleLimits
from offboard.vehicle.thrust_model import ThrustModel
from protocol.enums import TYPE_MASK_ATTITUDE
from protocol.frames import GRAVITY_M_S2, yaw_ned_from_yaw_world
from protocol.quaternion import q_from_euler_zyx

SCALE_LIMIT = 0.3
"""The thrust-efficiency correction stays within +-30 %."""


@dataclass(frozen=True)
class Setpoint:
    """What goes into one SET_ATTITUDE_TARGET, and why.

    Attributes:
        q_ned_frd: attitude [w, x, y, z], FRD body -> NED.
        thrust: normalized collective thrust, 0 .. 1.
        type_mask: SET_ATTITUDE_TARGET type mask.
        body_yaw_rate_frd: rad/s (0 unless the yaw is left to the vehicle).
        u_world: commanded specific force, world, m/s^2.
        e_pos: position error reference - estimate, world, m.
        saturated: the envelope limited the command.
    """

    q_ned_frd: np.ndarray
    thrust: float
    type_mask: int
    body_yaw_rate_frd: float
    u_world: np.ndarray
    e_pos: np.ndarray
    saturated: bool


class Guidance:
    """Tracking + attitude + thrust model for one vehicle.

    Args:
        limits: the mission's vehicle (mass, envelope).
        thrust_model: force (N) to normalized thrust (a fitted map, linear).
        gains: the tracking controller's.
        yaw_mode: how the yaw is commanded.
        yaw_hold: the yaw to hold, rad (None: the first one seen).
        adaptive_thrust: read the z integral as a thrust efficiency.
        drag_per_s: the vehicle's drag, deceleration per unit velocity,
            1/s, world x, y, z (`drag_feedforward`).
        tilt_correction_per_s: its attitude estimator's tilt correction
            rate, 1/s (`EstimatorLean`; 0: an estimate that does not lean).
        lag_s: how far the vehicle's thrust vector lags the command, s,
            world x, y, z: the feedback is led by it
            (`offboard.guidance.tracking.LeadFilter`).
        rotor_radius_m, rotor_height_m: its rotors' radius and their height
            above the ground when landed, m (`ground_effect_gain`; radius 0:
            no ground effect), once `ground_z_world` is known.
        battery_reference_v: the cell's voltage under load at which the
            thrust model holds, V, for a vehicle that does not compensate
            its battery (`offboard.guidance.battery_sag`); 0: it does.
    """

    def __init__(
        self,
        limits: VehicleLimits,
        thrust_model: ThrustModel,
        gains: TrackingGains | None = None,
        yaw_mode: YawMode = YawMode.HOLD,
        yaw_hold: float | None = None,
        adaptive_thrust: bool = True,
        drag_per_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
        tilt_correction_per_s: float = 0.0,
        lag_s: tuple[float, float, float] = (0.0, 0.0, 0.0),
        rotor_radius_m: float = 0.0,
        rotor_height_m: float = 0.0,
        battery_reference_v: float = 0.0,
    ):
        self.limits = limits
        self.thrust_model = thrust_model
        self.tracker = TrackingController(
            gains or TrackingGains(), Envelope.from_limits(limits), lag_s
        )
        self.adaptive_thrust = adaptive_thrust
        self.drag_per_s = np.array(drag_per_s, dtype=float)
        self.lean = EstimatorLean(tilt_correction_per_s, drag_per_s[:2])
        self.rotor_radius_m = rotor_radius_m
        self.rotor_height_m = rotor_height_m
        self.battery = BatterySag(battery_reference_v)
        self._spooled = False  # the z integral was raised on the ground
        self.ground_z_world: float | None = None
        """The ground's height, world, m (None: unknown, no ground effect)."""
        self._yaw_mode = yaw_mode
        self._yaw_hold = yaw_hold
        self._attitude: AttitudeCommander | None = None

    def step(
        self,
        t: float,
        ref: Reference,
        est: Estimate,
        yaw: float,
        battery_v: float | None = None,
    ) -> Setpoint:
        """The setpoint at vehicle time ``t`` for the vehicle's yaw ``yaw`` (rad).

        ``battery_v``: the cell's voltage as last reported, V (None: not
        known), for a vehicle that does not compensate its battery.

        With ``adaptive_thrust`` the z integral is read as a thrust efficiency:
        a vehicle that needs ``g + i_z`` to hover makes ``g / (g + i_z)`` of
        the force asked for, in every direction. So the integral is taken out
        of ``U`` and the total force scaled by ``(g + i_z) / g`` instead: the
        same thrust at hover, and horizontal accelerations no longer short by
        the same factor (a thrust-map error otherwise shows as a lateral lag).

        The feed-forward carries the drag the planned velocity meets, and
        the direction sent is corrected for the onboard estimator's lean
        (`offboard.guidance.vehicle_compensation`).
        """
        self._take_battery(t, battery_v)
        u_ff = drag_feedforward(ref.u, ref.velocity, self.drag_per_s)
        cmd = self.tracker.update(
            t, ref.position, ref.velocity, u_ff, est.position_world, est.velocity_world
        )
        u, scale = cmd.u_world, 1.0
        if self.adaptive_thrust:
            i_z = float(cmd.integral[2])
            scale = min(
                max((GRAVITY_M_S2 + i_z) / GRAVITY_M_S2, 1.0 - SCALE_LIMIT),
                1.0 + SCALE_LIMIT,
            )
            u = u - np.array([0.0, 0.0, i_z])
            if u[2] <= 0.0:  # keep a direction that points up
                u, scale = cmd.u_world, 1.0
        if self._attitude is None:  # HOLD keeps the yaw found at the first step
            hold = yaw if self._yaw_hold is None else self._yaw_hold
            self._attitude = AttitudeCommander(self._yaw_mode, self.limits.mass, hold)
        u = self.lean.correct(t, u, est.velocity_world)
        att = self._attitude.command(u, yaw, ref.velocity)
        scale /= self._ground_gain(float(est.position_world[2]))
        scale *= self.battery.force_factor()
        return Setpoint(
            q_ned_frd=att.q_ned_frd,
            thrust=self.thrust_model.normalized_from_force(att.thrust_n * scale),
            type_mask=att.type_mask,
            body_yaw_rate_frd=att.body_yaw_rate_frd or 0.0,
            u_world=cmd.u_world,
            e_pos=cmd.e_pos,
            saturated=cmd.saturated,
        )

    def _take_battery(self, t: float, battery_v: float | None) -> None:
        """Follow the cell's voltage; hand over what the integral learned of it.

        When the battery's factor engages after a spool-up on the ground,
        the z integral has found the thrust efficiency at that cell's charge
        (the vehicle lifted off at it): it is shifted to keep the same force
        with the factor now in the command (else both would count the cell's
        state and the height jump). A flight begun in the air (a takeover)
        has learned nothing to hand over: the factor simply engages.
        """
        engaged = self.battery.update(t, battery_v)
        if not (engaged and self._spooled and self.adaptive_thrust):
            return
        i_z = float(self.tracker.integral[2])
        k = self.battery.force_factor()
        shifted = (GRAVITY_M_S2 + i_z) / k - GRAVITY_M_S2
        self.tracker.shift_integral(np.array([0.0, 0.0, shifted - i_z]))

    def set_gains(self, gains: TrackingGains) -> None:
        """Fly with ``gains`` from now on; the tracker starts over.

        Before the flight: the loop's delay is known once the position
        source is measured (`offboard.guidance.gain_design.loop_delay_s`).
        """
        self.tracker = TrackingController(
            gains, self.tracker.envelope, self.tracker.lag_s
        )

    def spool_up(self, t: float, rate_m_s3: float) -> None:
        """On the ground before lift-off: raise the thrust efficiency (z integral).

        Args:
            t: vehicle time, s (the step to come is at ``t`` or later).
            rate_m_s3: how fast, m/s^2 per s of time since the previous call.
        """
        self.tracker.raise_integral(t, np.array([0.0, 0.0, rate_m_s3]))
        self._spooled = True

    def _ground_gain(self, z_world: float) -> float:
        """The ground effect's thrust gain at height ``z_world`` (1: none known)."""
        if self.ground_z_world is None:
            return 1.0
        height = z_world - self.ground_z_world + self.rotor_height_m
        return ground_effect_gain(height, self.rotor_radius_m)

    def idle(self, yaw: float) -> Setpoint:
        """Level at ``yaw`` with zero thrust: what to stream on the ground."""
        q = q_from_euler_zyx(0.0, 0.0, yaw_ned_from_yaw_world(yaw))
        return Setpoint(
            q, 0.0, TYPE_MASK_ATTITUDE, 0.0, np.zeros(3), np.zeros(3), False
        )
