"""The vehicle's own state estimate: the true state, late and noisy.

A real vehicle reports what its onboard estimator believes, not the truth:
a PX4 vehicle streams it as LOCAL_POSITION_NED (or ODOMETRY), a Crazyflie
as its ``stateEstimate`` log. The emulator models that estimate as the true
state ``latency_s`` ago (linearly interpolated between the physics passes
it has seen) with Gaussian noise of ``noise_m`` per axis on the position;
the velocity is the true velocity of the same instant, noise-free. The
sample carries the instant it describes (``t_sample``), as a vehicle's
estimate is stamped with its own time, so a client that reads the stamp
sees the latency. With the defaults (no noise, no latency) it is the true
state now, which is what LOCAL_POSITION_NED reported before this model.

This is the one estimate of the emulator: every interface that reports the
vehicle's own position (the MAVLink telemetry, `sitl.px4.telemetry`, and
any other protocol the emulator speaks) reads it from one `StateEstimate`,
so they all report the same belief. World frame (z up), SI units,
vehicle seconds.

External positions (a lab's motion capture sent to a Crazyflie over CRTP,
``extpos``) are fused by `StateEstimate.fuse_external`: each one moves an
offset of the estimate from the truth a fraction `EXTPOS_GAIN` of the way
toward it (a Kalman filter trusting a 1 cm external position), so the
estimate follows what it is told; the offset is kept when they stop (dead
reckoning keeps its error).
"""

from __future__ import annotations

import math
import random
from collections import deque
from dataclasses import dataclass

Vector = tuple[float, float, float]

MAX_LATENCY_S = 1.0
"""Largest latency the estimate keeps history for, s."""
EXTPOS_GAIN = 0.2
"""Fraction of an external position's innovation taken per sample (about a
50 ms time constant at 100 Hz)."""


@dataclass(frozen=True)
class EstimateConfig:
    """How far the vehicle's own estimate is from the truth (m, s).

    Attributes:
        noise_m: standard deviation of the position noise, per axis, m.
        latency_s: age of the state the estimate describes, s.
    """

    noise_m: float = 0.0
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        checks = [
            (math.isfinite(self.noise_m) and self.noise_m >= 0, "noise_m",
             self.noise_m, "a finite value >= 0 m"),
            (0 <= self.latency_s <= MAX_LATENCY_S, "latency_s", self.latency_s,
             f"0 <= latency <= {MAX_LATENCY_S:g} s"),
        ]  # fmt: skip
        for ok, name, value, expected in checks:
            if not ok:
                raise ValueError(f"estimate {name} = {value!r}: expected {expected}")


@dataclass(frozen=True)
class EstimateSample:
    """What the vehicle believes of the instant ``t_sample`` (vehicle s).

    Attributes:
        t_sample: the instant described, vehicle s (>= 0).
        position_world: m, world (z up), with the noise.
        velocity_world: m/s, world.
    """

    t_sample: float
    position_world: Vector
    velocity_world: Vector


class StateEstimate:
    """The true state as the physics passes give it; `at` reads the estimate."""

    def __init__(self, config: EstimateConfig | None = None, seed: int | None = None):
        self.config = config or EstimateConfig()
        # its own stream of noise: the mocap's (seeded alike) stays as it was
        self._rng = random.Random(None if seed is None else f"estimate-{seed}")
        self._history: deque[tuple[float, Vector, Vector]] = deque()
        self._offset_world: Vector = (0.0, 0.0, 0.0)
        self.external_fused = 0
        """External positions fused (`fuse_external`)."""

    def observe(self, t: float, position_world: Vector, velocity_world: Vector) -> None:
        """The true state at vehicle time ``t`` (s), after a physics pass."""
        h = self._history
        if h and t <= h[-1][0]:
            h[-1] = (t, position_world, velocity_world)  # the same instant again
        else:
            h.append((t, position_world, velocity_world))
        keep_from = t - self.config.latency_s
        while len(h) > 2 and h[1][0] <= keep_from:
            h.popleft()

    def at(self, t: float) -> EstimateSample:
        """The estimate reported at vehicle time ``t``: the state ``latency_s`` ago.

        Raises:
            RuntimeError: no state observed yet.
        """
        if not self._history:
            raise RuntimeError("state estimate: no state observed yet")
        t_sample = max(0.0, t - self.config.latency_s)
        position, velocity = self._interpolate(t_sample)
        position = _add(position, self._offset_world)
        sigma = self.config.noise_m
        if sigma > 0.0:
            position = tuple(p + self._rng.gauss(0.0, sigma) for p in position)  # type: ignore[assignment]
        return EstimateSample(t_sample, position, velocity)

    def fuse_external(self, t: float, position_world: Vector) -> None:
        """Pull the estimate toward an external position received at ``t`` (s).

        ``position_world`` (m, world, z up) is compared with what the
        estimate believes now (without its noise); the offset moves
        `EXTPOS_GAIN` of the difference. Ignored before any state.
        """
        if not self._history:
            return
        believed, _ = self._interpolate(max(0.0, t - self.config.latency_s))
        believed = _add(believed, self._offset_world)
        innovation = tuple(z - b for z, b in zip(position_world, believed, strict=True))
        step = tuple(EXTPOS_GAIN * d for d in innovation)
        self._offset_world = _add(self._offset_world, step)  # type: ignore[arg-type]
        self.external_fused += 1

    def _interpolate(self, t: float) -> tuple[Vector, Vector]:
        """The state at ``t``, linear between the two passes around it."""
        h = self._history
        if t <= h[0][0]:
            return h[0][1], h[0][2]
        for k in range(len(h) - 1, 0, -1):
            t0, p0, v0 = h[k - 1]
            t1, p1, v1 = h[k]
            if t0 <= t:
                if t >= t1:
                    return p1, v1
                w = (t - t0) / (t1 - t0)
                return _lerp(p0, p1, w), _lerp(v0, v1, w)
        return h[0][1], h[0][2]


def _lerp(a: Vector, b: Vector, w: float) -> Vector:
    """``a + w (b - a)``, per component."""
    return (
        a[0] + w * (b[0] - a[0]),
        a[1] + w * (b[1] - a[1]),
        a[2] + w * (b[2] - a[2]),
    )


def _add(a: Vector, b: Vector) -> Vector:
    """``a + b``, per component."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def add_estimate_arguments(p) -> None:
    """Add ``--no-mocap``, ``--estimate-noise M``, ``--estimate-latency S``."""
    p.add_argument(
        "--no-mocap",
        action="store_true",
        help="no motion-capture ODOMETRY: only the vehicle's own estimate, as PX4",
    )
    p.add_argument(
        "--estimate-noise",
        type=float,
        default=0.0,
        metavar="M",
        help="m per axis: the vehicle's own position estimate's noise",
    )
    p.add_argument(
        "--estimate-latency",
        type=float,
        default=0.0,
        metavar="S",
        help="s: the age of the state the vehicle's own estimate describes",
    )


def estimate_from_args(a) -> EstimateConfig:
    """The estimate of parsed ``--estimate-noise`` and ``--estimate-latency``."""
    return EstimateConfig(noise_m=a.estimate_noise, latency_s=a.estimate_latency)
