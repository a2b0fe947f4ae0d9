"""The onboard attitude estimator: Mahony's filter (realism ``estimator``).

Both profiles' firmware fuse gyro and accelerometer with Mahony's filter
(``sensfusion6``; FW-2014 at 250 Hz, the current firmware's complementary
estimator likewise): at each update of ``dt``, with the gyro w (rad/s, body
FLU) and the accelerometer a (any unit, body FLU):

- the gravity direction the estimate expects, v = R(q)^T z (half of it, as
  Mahony writes it), and the half error e = a_unit x v_half;
- an integral feedback I += twoKi e dt (if twoKi > 0), applied to the gyro;
- the proportional feedback w += twoKp e: the estimate's tilt error decays
  as e^(-t twoKp / 2) (a time constant of 2.5 s with twoKp = 0.8);
- q += 0.5 q ⊗ (0, w) dt, renormalised.

With no accelerometer (|a| = 0: free fall) only the gyro is integrated. The
accelerometer sees specific force, so during a sustained horizontal
acceleration it pulls the estimate toward the tilt of the specific force:
for a drag-free quadrotor that is body z, i.e. toward level, by about
twoKp / 2 of the tilt per second (crazyflie.md §14.4).

The estimate starts at the true attitude (assumed: heading aligned at boot,
as by an external pose; the firmware itself starts at yaw 0). Euler angles
come out as the firmware reports them: roll, legacy pitch (> 0 nose up),
yaw, degrees.
"""

from __future__ import annotations

import math

_DEG = 180.0 / math.pi


class MahonyEstimator:
    """q_world_body estimate [w, x, y, z] and its integral feedback."""

    __slots__ = ("two_kp", "two_ki", "dt", "qw", "qx", "qy", "qz", "ix", "iy", "iz")

    def __init__(
        self,
        two_kp: float,
        two_ki: float,
        rate_hz: float,
        q_world_body: tuple[float, float, float, float],
    ):
        """An estimator at ``q_world_body``.

        Args:
            two_kp: twice the proportional gain (sensfusion6's twoKp).
            two_ki: twice the integral gain (twoKi), 0: none.
            rate_hz: update rate, Hz.
            q_world_body: initial estimate [w, x, y, z].
        """
        self.two_kp, self.two_ki, self.dt = two_kp, two_ki, 1.0 / rate_hz
        self.qw, self.qx, self.qy, self.qz = q_world_body
        self.ix = self.iy = self.iz = 0.0

    def update(
        self, gyro_rad_s: tuple[float, float, float], acc: tuple[float, float, float]
    ) -> None:
        """One update with the gyro (rad/s, FLU) and the accelerometer (FLU)."""
        gx, gy, gz = gyro_rad_s
        ax, ay, az = acc
        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        dt = self.dt
        n2 = ax * ax + ay * ay + az * az
        if n2 > 0.0:
            r = 1.0 / math.sqrt(n2)
            ax, ay, az = ax * r, ay * r, az * r
            vx = qx * qz - qw * qy  # half the expected gravity direction, body
            vy = qw * qx + qy * qz
            vz = qw * qw - 0.5 + qz * qz
            ex = ay * vz - az * vy
            ey = az * vx - ax * vz
            ez = ax * vy - ay * vx
            if self.two_ki > 0.0:
                k = self.two_ki * dt
                self.ix += k * ex
                self.iy += k * ey
                self.iz += k * ez
                gx, gy, gz = gx + self.ix, gy + self.iy, gz + self.iz
            kp = self.two_kp
            gx, gy, gz = gx + kp * ex, gy + kp * ey, gz + kp * ez
        h = 0.5 * dt
        gx, gy, gz = gx * h, gy * h, gz * h
        nw = qw - qx * gx - qy * gy - qz * gz
        nx = qx + qw * gx + qy * gz - qz * gy
        ny = qy + qw * gy - qx * gz + qz * gx
        nz = qz + qw * gz + qx * gy - qy * gx
        r = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.qw, self.qx, self.qy, self.qz = nw * r, nx * r, ny * r, nz * r

    @property
    def q_world_body(self) -> tuple[float, float, float, float]:
        """The estimate [w, x, y, z]."""
        return (self.qw, self.qx, self.qy, self.qz)

    def euler_deg(self) -> tuple[float, float, float]:
        """Roll, legacy pitch (> 0 nose up), yaw, deg, as the firmware reports them."""
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        s = 2.0 * (w * y - z * x)
        pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return roll * _DEG, -pitch * _DEG, yaw * _DEG
