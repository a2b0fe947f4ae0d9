"""The firmware PID law and the 2nd-order Butterworth low-pass it uses.

PID (crazyflie.md §4), one update per loop tick of period ``dt``:

- error e = desired - measured (for an angle loop with ``wrap``, wrapped
  to ±180°);
- integral I += e·dt, clamped to ±``integral_limit`` (0: no clamp);
- derivative: on the measurement, D = -(measured - previous)/dt (current
  firmware; the delta is wrapped for the yaw angle, so there is no
  derivative kick), or on the error, D = (e - previous e)/dt (FW-2014);
- output kp·e + ki·I + kd·D + kff·desired, clamped to ±``output_limit``
  (0: unlimited).

Units are the loop's: degrees and deg/s in, deg/s or motor counts out.
"""

from __future__ import annotations

import math
import struct

from sitl.profile import PidGains

_F32 = struct.Struct("<f")
_pack, _unpack = _F32.pack, _F32.unpack
_F32X2 = struct.Struct("<2f")
_F32X3 = struct.Struct("<3f")
_pack2, _unpack2 = _F32X2.pack, _F32X2.unpack
_pack3, _unpack3 = _F32X3.pack, _F32X3.unpack


def f32(x: float) -> float:
    """``x`` rounded to the nearest float32 (as a C ``float`` holds it)."""
    return _unpack(_pack(x))[0]


def wrap32(x: float) -> float:
    """The firmware's angle wrap in single precision: ±360° steps into ±180°."""
    while x > 180.0:
        x = f32(x - 360.0)
    while x < -180.0:
        x = f32(x + 360.0)
    return x


class Pid:
    """One PID loop with its state (plain floats, for speed)."""

    __slots__ = (
        "kp", "ki", "kd", "kff", "i_limit", "out_limit", "dt", "on_measurement",
        "wrap", "integral", "prev_measured", "prev_error",
    )  # fmt: skip

    def __init__(
        self, gains: PidGains, dt: float, d_on_measurement: bool, wrap: bool = False
    ):
        """Create a PID at rest.

        Args:
            gains: the loop's gains and limits.
            dt: update period, s.
            d_on_measurement: D on the measurement (True) or the error.
            wrap: the quantity is an angle in degrees; wrap error and D
                delta into ±180° (the yaw angle loop).
        """
        self.kp, self.ki, self.kd, self.kff = gains.kp, gains.ki, gains.kd, gains.kff
        self.i_limit = gains.integral_limit
        self.out_limit = gains.output_limit
        self.dt = dt
        self.on_measurement = d_on_measurement
        self.wrap = wrap
        self.integral = 0.0
        self.prev_measured = 0.0
        self.prev_error = 0.0

    def update(self, desired: float, measured: float) -> float:
        """One loop tick: the output for ``desired`` and ``measured``."""
        error = desired - measured
        if self.wrap:
            error = math.remainder(error, 360.0)
        dt = self.dt
        integral = self.integral + error * dt
        limit = self.i_limit
        if limit:
            integral = limit if integral > limit else max(integral, -limit)
        self.integral = integral
        if self.on_measurement:
            delta = measured - self.prev_measured
            if self.wrap:
                delta = math.remainder(delta, 360.0)
            deriv = -delta / dt
        else:
            deriv = (error - self.prev_error) / dt
        self.prev_measured = measured
        self.prev_error = error
        out = (
            self.kp * error + self.ki * integral + self.kd * deriv + self.kff * desired
        )
        limit = self.out_limit
        if limit:
            out = limit if out > limit else max(out, -limit)
        return out

    def reset(self, measured: float) -> None:
        """Forget the integral and the history; start from ``measured``."""
        self.integral = 0.0
        self.prev_error = 0.0
        self.prev_measured = measured


class Pid32(Pid):
    """`Pid` computed as the firmware does, in single precision.

    Every input, gain and intermediate is rounded to float32 after each
    operation, in the firmware's order: P, then D, then I (the integral
    clamped), then the feed-forward, each added to the output. (A product,
    quotient or sum of two float32 values rounded once from double
    precision is the float32 result; independent values are rounded
    together, for speed.)
    """

    __slots__ = ()

    def __init__(
        self, gains: PidGains, dt: float, d_on_measurement: bool, wrap: bool = False
    ):
        super().__init__(gains, dt, d_on_measurement, wrap)
        self.kp, self.ki, self.kd = f32(self.kp), f32(self.ki), f32(self.kd)
        self.kff, self.i_limit = f32(self.kff), f32(self.i_limit)
        self.out_limit, self.dt = f32(self.out_limit), f32(self.dt)

    def update(self, desired: float, measured: float) -> float:
        """One loop tick in float32: the output for ``desired`` and ``measured``."""
        desired, measured = _unpack2(_pack2(desired, measured))
        if self.on_measurement:
            error, delta = _unpack2(
                _pack2(desired - measured, measured - self.prev_measured)
            )
            if self.wrap:
                error, delta = wrap32(error), wrap32(delta)
            p, deriv, step = _unpack3(
                _pack3(self.kp * error, -delta / self.dt, error * self.dt)
            )
        else:
            error = f32(desired - measured)
            if self.wrap:
                error = wrap32(error)
            change = f32(error - self.prev_error)
            p, deriv, step = _unpack3(
                _pack3(self.kp * error, change / self.dt, error * self.dt)
            )
        self.prev_measured = measured
        self.prev_error = error
        if self.kd:
            d, integral = _unpack2(_pack2(self.kd * deriv, self.integral + step))
        else:  # kd 0: the D term is +-0 and P + D is P, exactly
            d, integral = 0.0, _unpack(_pack(self.integral + step))[0]
        limit = self.i_limit
        if limit:
            integral = limit if integral > limit else max(integral, -limit)
        self.integral = integral
        pd, i = _unpack2(_pack2(p + d, self.ki * integral))
        out = _unpack(_pack(pd + i))[0]
        if self.kff:
            out = f32(out + f32(self.kff * desired))
        limit = self.out_limit
        if limit:
            out = limit if out > limit else max(out, -limit)
        return out

    def reset(self, measured: float) -> None:
        """Forget the integral and the history; start from ``measured`` (float32)."""
        super().reset(f32(measured))


class LowPass2:
    """2nd-order Butterworth low-pass, bilinear transform with pre-warping.

    The cutoff ``cutoff_hz`` at sample rate ``sample_hz`` maps to the analog
    prototype frequency tan(pi fc/fs); the filter runs in direct form II.
    It starts at rest (output 0), as a gyro at rest does.
    """

    __slots__ = ("b0", "b1", "b2", "a1", "a2", "d1", "d2")

    def __init__(self, sample_hz: float, cutoff_hz: float):
        """Design the filter.

        Args:
            sample_hz: sample rate, Hz.
            cutoff_hz: -3 dB frequency, Hz (0 < cutoff < sample_hz / 2).
        """
        if not 0.0 < cutoff_hz < 0.5 * sample_hz:
            raise ValueError(f"cutoff {cutoff_hz} Hz: expected in (0, {sample_hz / 2})")
        w = math.tan(math.pi * cutoff_hz / sample_hz)
        k = math.sqrt(2.0) * w  # 2 cos(pi/4) w: Butterworth damping
        norm = 1.0 / (1.0 + k + w * w)
        self.b0 = w * w * norm
        self.b1 = 2.0 * self.b0
        self.b2 = self.b0
        self.a1 = 2.0 * (w * w - 1.0) * norm
        self.a2 = (1.0 - k + w * w) * norm
        self.d1 = 0.0
        self.d2 = 0.0

    def update(self, sample: float) -> float:
        """Filter one sample; returns the output."""
        d1, d2 = self.d1, self.d2
        d0 = sample - self.a1 * d1 - self.a2 * d2
        self.d2 = d1
        self.d1 = d0
        return self.b0 * d0 + self.b1 * d1 + self.b2 * d2
