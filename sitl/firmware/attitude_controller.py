"""The onboard PID attitude cascade: angle PID -> rate PID, at the profile's rates.

One `AttitudeController.update` per stabilizer (main-loop) tick, with the
firmware's step counter (crazyflie.md §2, §6):

1. On attitude ticks (``step % (main_hz / attitude_hz) == 0``):
   - yaw, current firmware (``yaw_mode = "angle"``): the yaw-rate setpoint
     is integrated into a yaw angle setpoint, yaw_des += rate·dt wrapped to
     ±180°, which the yaw angle PID (error and D delta wrapped) turns into
     a desired yaw rate; FW-2014 (``"rate"``): the yaw-rate setpoint is the
     desired yaw rate, refreshed every tick;
   - roll and legacy pitch: angle PID, degrees -> desired rate, deg/s
     (unlimited).
2. On rate ticks: the rate PIDs on the measured rates (gyro.x, **-gyro.y**
   to match the legacy pitch, gyro.z), outputs saturated to
   ±``rate_output_limit`` and truncated to integers (int16 counts).
3. Every tick: thrust is passed through unchanged (attitude mode: no tilt
   compensation, no hover offset); the yaw output is negated
   (control.yaw = -yaw output) for the mixer.
4. If thrust == 0: the outputs are 0, every PID restarts from the current
   measurement (integral 0) and the yaw angle setpoint from the current yaw.

With the firmware's tick semantics (``semantics``, the realism effect
``firmware``; crazyflie.md §14b, §14.3) instead:

- the angle PID integrates and differentiates with ``attitude_dt_s`` (FW-2014:
  1/500 s while it runs at 250 Hz);
- thrust is latched: taken from the setpoint only on attitude ticks and held
  between them, and the thrust == 0 test of step 4 reads the held value;
- the reset sets the rate PIDs' previous measurement to 0, not to the gyro
  (the first D term after it sees the whole gyro value as a step);
- with ``float32``, the PIDs and the yaw target are computed in single
  precision, rounded after each operation as on the vehicle
  (`sitl.firmware.pid.Pid32`; the yaw target ``yaw_des + rate·dt`` wrapped by
  ±360° steps).

Angles in degrees (roll > 0: right side down; pitch: legacy, > 0 nose up;
yaw > 0: counter-clockwise from above), rates in deg/s, outputs in counts.
"""

from __future__ import annotations

import math

from sitl.firmware.pid import Pid, Pid32, f32, wrap32
from sitl.profile import ControllerParams, LoopRates
from sitl.profile_realism import FirmwareSemantics


def _yaw_target_f32(yaw_des: float, rate: float, dt: float) -> float:
    """The firmware's yaw target step in single precision: capAngle(yaw + rate dt)."""
    return wrap32(f32(yaw_des + f32(f32(rate) * dt)))


class AttitudeController:
    """The PID cascade of one vehicle, with its state.

    Attributes:
        thrust: control.thrust, counts (the setpoint thrust).
        roll_out: control.roll, counts.
        pitch_out: control.pitch, counts (legacy sign: > 0 nose up).
        yaw_out: control.yaw, counts, already negated (> 0: clockwise).
        roll_rate_des: desired roll rate from the angle loop, deg/s.
        pitch_rate_des: desired legacy pitch rate, deg/s.
        yaw_rate_des: desired yaw rate, deg/s (CCW > 0).
        yaw_des: yaw angle setpoint, deg (``yaw_mode = "angle"``).
    """

    __slots__ = (
        "att_div", "rate_div", "dt_att", "limit", "roll", "pitch", "yaw",
        "roll_rate", "pitch_rate", "yaw_rate", "thrust", "roll_out", "pitch_out",
        "yaw_out", "roll_rate_des", "pitch_rate_des", "yaw_rate_des", "yaw_des",
        "latched", "reset_zero", "yaw_f32", "dt_yaw32",
    )  # fmt: skip

    def __init__(
        self,
        params: ControllerParams,
        rates: LoopRates,
        semantics: FirmwareSemantics | None = None,
    ):
        """Build the six (or five) PIDs at the profile's loop rates.

        Args:
            params: gains, D-term style, yaw mode, output limit.
            rates: loop rates, Hz.
            semantics: the firmware's tick semantics (realism effect
                ``firmware``); None: the idealised controller.
        """
        self.att_div = rates.main_hz // rates.attitude_hz
        self.rate_div = rates.main_hz // rates.rate_hz
        self.dt_att = 1.0 / rates.attitude_hz
        self.latched = self.reset_zero = self.yaw_f32 = False
        if semantics is not None:
            self.dt_att = semantics.attitude_dt_s
            self.latched = semantics.thrust_latched
            self.reset_zero = semantics.rate_reset_to_zero
            self.yaw_f32 = semantics.float32
        self.dt_yaw32 = f32(self.dt_att)
        pid = Pid32 if self.yaw_f32 else Pid
        dt_rate = 1.0 / rates.rate_hz
        on_meas = params.d_term == "measurement"
        self.limit = params.rate_output_limit
        self.roll = pid(params.roll_angle, self.dt_att, on_meas)
        self.pitch = pid(params.pitch_angle, self.dt_att, on_meas)
        self.yaw = None
        if params.yaw_angle is not None:
            self.yaw = pid(params.yaw_angle, self.dt_att, on_meas, wrap=True)
        self.roll_rate = pid(params.roll_rate, dt_rate, on_meas)
        self.pitch_rate = pid(params.pitch_rate, dt_rate, on_meas)
        self.yaw_rate = pid(params.yaw_rate, dt_rate, on_meas)
        self.thrust = 0.0
        self.roll_out = self.pitch_out = self.yaw_out = 0
        self.roll_rate_des = self.pitch_rate_des = self.yaw_rate_des = 0.0
        self.yaw_des = 0.0

    def needs_attitude(self, step: int, thrust: float) -> bool:
        """Whether `update` at ``step`` reads the measured attitude."""
        if step % self.att_div == 0:
            return True
        return (self.thrust if self.latched else thrust) == 0

    def update(
        self,
        step: int,
        thrust: float,
        setpoint: tuple[float, float, float],
        attitude: tuple[float, float, float],
        gyro: tuple[float, float, float],
    ) -> None:
        """One stabilizer tick.

        Args:
            step: the firmware's step counter (starts at 1).
            thrust: setpoint thrust, counts (0: motors off, PIDs reset).
            setpoint: roll (deg), legacy pitch (deg), yaw rate (deg/s, CCW
                > 0: the packet's yaw field negated).
            attitude: measured roll, legacy pitch, yaw, deg; read only when
                `needs_attitude` is true.
            gyro: measured body rates x, y, z FLU (as the gyro gives them,
                not sign-adjusted), deg/s.
        """
        roll_sp, pitch_sp, yaw_rate_sp = setpoint
        if step % self.att_div == 0:
            roll, pitch, yaw = attitude
            self.roll_rate_des = self.roll.update(roll_sp, roll)
            self.pitch_rate_des = self.pitch.update(pitch_sp, pitch)
            if self.yaw is not None:
                if self.yaw_f32:
                    self.yaw_des = _yaw_target_f32(
                        self.yaw_des, yaw_rate_sp, self.dt_yaw32
                    )
                else:
                    yaw_des = self.yaw_des + yaw_rate_sp * self.dt_att
                    self.yaw_des = math.remainder(yaw_des, 360.0)
                self.yaw_rate_des = self.yaw.update(self.yaw_des, yaw)
        if self.yaw is None:
            self.yaw_rate_des = yaw_rate_sp
        gx, gy, gz = gyro
        if step % self.rate_div == 0:
            lim = self.limit
            out = self.roll_rate.update(self.roll_rate_des, gx)
            self.roll_out = int(lim if out > lim else -lim if out < -lim else out)
            out = self.pitch_rate.update(self.pitch_rate_des, -gy)
            self.pitch_out = int(lim if out > lim else -lim if out < -lim else out)
            out = self.yaw_rate.update(self.yaw_rate_des, gz)
            self.yaw_out = -int(lim if out > lim else -lim if out < -lim else out)
        if not self.latched or step % self.att_div == 0:
            self.thrust = thrust
        if self.thrust == 0:
            self.reset(attitude, gyro)

    def reset(
        self, attitude: tuple[float, float, float], gyro: tuple[float, float, float]
    ) -> None:
        """Zero the outputs; restart every PID from the current measurement.

        Args:
            attitude: roll, legacy pitch, yaw, deg.
            gyro: body rates x, y, z FLU, deg/s (ignored with the
                firmware's reset to 0).
        """
        roll, pitch, yaw = attitude
        self.roll_out = self.pitch_out = self.yaw_out = 0
        self.roll.reset(roll)
        self.pitch.reset(pitch)
        if self.yaw is not None:
            self.yaw.reset(yaw)
        self.yaw_des = f32(yaw) if self.yaw_f32 else yaw
        if self.reset_zero:
            gyro = (0.0, 0.0, 0.0)
        self.roll_rate.reset(gyro[0])
        self.pitch_rate.reset(-gyro[1])
        self.yaw_rate.reset(gyro[2])
