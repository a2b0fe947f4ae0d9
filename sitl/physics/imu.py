"""The simulated IMU: gyro and accelerometer with white noise and a constant bias.

Realism effect ``estimator`` (with `sitl.firmware.attitude_estimator`). Per
sample at ``sample_hz``, each axis independently:

- gyro = true body rate + bias_g + N(0, sigma_g), sigma_g = density_g ·
  sqrt(sample_hz / 2) (white noise of that density over the Nyquist band);
- accelerometer = true specific force + bias_a + N(0, sigma_a), likewise.

The biases are drawn once at boot, uniform in ±``bias`` per axis (the
residual after the firmware's start-up calibration), from the vehicle's
seeded generator, which also seeds the noise (drawn in blocks, for speed).
Units: gyro deg/s, accelerometer g, body FLU.
"""

from __future__ import annotations

import math
import random

import numpy as np

from sitl.profile_realism import ImuParams

_BLOCK = 3 * 4096


class Imu:
    """One IMU's biases and noise levels."""

    __slots__ = ("gyro_bias", "acc_bias", "gyro_sigma", "acc_sigma", "_gen",
                 "_normals", "_next")  # fmt: skip

    def __init__(self, params: ImuParams, sample_hz: float, rng: random.Random):
        """Draw the biases; the noise spreads at ``sample_hz``."""
        band = math.sqrt(0.5 * sample_hz)
        self.gyro_sigma = params.gyro_noise_deg_s_rt_hz * band
        self.acc_sigma = params.acc_noise_g_rt_hz * band
        b, a = params.gyro_bias_deg_s, params.acc_bias_g
        self.gyro_bias = tuple(rng.uniform(-b, b) for _ in range(3))
        self.acc_bias = tuple(rng.uniform(-a, a) for _ in range(3))
        self._gen = np.random.default_rng(rng.getrandbits(64))
        self._normals: list[float] = []
        self._next = 0

    def _three(self) -> tuple[float, float, float]:
        """Three standard normal draws."""
        k = self._next
        if k + 3 > len(self._normals):
            self._normals = self._gen.standard_normal(_BLOCK).tolist()
            k = 0
        self._next = k + 3
        n = self._normals
        return n[k], n[k + 1], n[k + 2]

    def gyro(self, true_deg_s: tuple[float, float, float]) -> tuple[float, ...]:
        """A gyro sample, deg/s, body FLU."""
        s, b = self.gyro_sigma, self.gyro_bias
        n0, n1, n2 = self._three()
        return (true_deg_s[0] + b[0] + s * n0, true_deg_s[1] + b[1] + s * n1,
                true_deg_s[2] + b[2] + s * n2)  # fmt: skip

    def accelerometer(self, true_g: tuple[float, float, float]) -> tuple[float, ...]:
        """An accelerometer sample, g, body FLU."""
        s, b = self.acc_sigma, self.acc_bias
        n0, n1, n2 = self._three()
        return (true_g[0] + b[0] + s * n0, true_g[1] + b[1] + s * n1,
                true_g[2] + b[2] + s * n2)  # fmt: skip
