"""An independent float32 statement of the current firmware's PID controller + mixer.

Written from the prose of crazyflie.md §4 (PID law), §6 (controller data
flow), §9 (legacy X mixer and cap) and §14b (thrust latched at the attitude
rate, rate PIDs reset to a previous measurement of 0, the yaw target in
float32), with every quantity a float32 as on the vehicle, so that
`sitl.firmware.attitude_controller` can be checked against it tick for tick
on arbitrary input sequences. It shares no code with ``sitl``.
"""

from __future__ import annotations

import numpy as np

F = np.float32
INT16 = 32767


def _wrap(x):
    while x > F(180.0):
        x = F(x - F(360.0))
    while x < F(-180.0):
        x = F(x + F(360.0))
    return x


class RefPid:
    """pid.c in float32: D on the measurement, integral clamp, optional wrap."""

    def __init__(self, kp, ki, kd, ilimit, dt, wrap=False):
        self.kp, self.ki, self.kd = F(kp), F(ki), F(kd)
        self.ilimit, self.dt, self.wrap = F(ilimit), F(dt), wrap
        self.integ = F(0.0)
        self.prev = F(0.0)

    def update(self, desired, measured):
        """One tick: P, then D, then I, each rounded to float32."""
        err = F(desired - measured)
        if self.wrap:
            err = _wrap(err)
        self.integ = F(self.integ + F(err * self.dt))
        if self.integ > self.ilimit:
            self.integ = self.ilimit
        elif self.integ < -self.ilimit:
            self.integ = -self.ilimit
        delta = F(measured - self.prev)
        if self.wrap:
            delta = _wrap(delta)
        deriv = F(-delta / self.dt)
        self.prev = F(measured)
        out = F(F(self.kp * err) + F(self.kd * deriv))
        return F(out + F(self.ki * self.integ))

    def reset(self, measured):
        """Integral 0, previous measurement ``measured``."""
        self.integ = F(0.0)
        self.prev = F(measured)


def _sat16(x) -> int:
    x = float(x)
    return int(INT16 if x > INT16 else -INT16 if x < -INT16 else x)


class RefController:
    """controller_pid.c for legacy RPYT (attitude mode, yaw rate), CF2 gains."""

    def __init__(self):
        dt = 1.0 / 500.0
        self.roll = RefPid(6, 3, 0, 20, dt)
        self.pitch = RefPid(6, 3, 0, 20, dt)
        self.yaw = RefPid(6, 1, 0.35, 360, dt, wrap=True)
        self.roll_rate = RefPid(250, 500, 2.5, 33.3, dt)
        self.pitch_rate = RefPid(250, 500, 2.5, 33.3, dt)
        self.yaw_rate = RefPid(120, 16.7, 0, 166.7, dt)
        self.dt = F(dt)
        self.yaw_des = F(0.0)
        self.thrust = F(0.0)
        self.out = (0, 0, 0)

    def tick(self, step, thrust, roll_sp, pitch_sp, yaw_rate_sp, att, gyro):
        """One 1 kHz tick; the control outputs (roll, pitch, yaw negated)."""
        if step % 2 == 0:
            self.yaw_des = _wrap(F(self.yaw_des + F(F(yaw_rate_sp) * self.dt)))
            self.thrust = F(thrust)
            rr = self.roll.update(F(roll_sp), F(att[0]))
            pr = self.pitch.update(F(pitch_sp), F(att[1]))
            yr = self.yaw.update(self.yaw_des, F(att[2]))
            r = _sat16(self.roll_rate.update(rr, F(gyro[0])))
            p = _sat16(self.pitch_rate.update(pr, F(-F(gyro[1]))))
            y = _sat16(self.yaw_rate.update(yr, F(gyro[2])))
            self.out = (r, p, -y)
        if self.thrust == 0:
            self.out = (0, 0, 0)
            self.roll.reset(F(att[0]))
            self.pitch.reset(F(att[1]))
            self.yaw.reset(F(att[2]))
            for pid in (self.roll_rate, self.pitch_rate, self.yaw_rate):
                pid.reset(F(0.0))
            self.yaw_des = F(att[2])
        return self.out


def ref_mix(thrust, roll, pitch, yaw):
    """Legacy X mixer: halving toward zero, int32 motors, the cap, idle 0."""
    r, p = int(roll / 2), int(pitch / 2)
    t = float(thrust)
    m = [int(t - r + p + yaw), int(t - r - p - yaw),
         int(t + r - p + yaw), int(t + r + p - yaw)]  # fmt: skip
    excess = max(m) - 65535
    if excess > 0:
        m = [x - excess for x in m]
    return tuple(max(x, 0) for x in m)
