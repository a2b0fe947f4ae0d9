"""Plans: the planner's output, a frozen zero-order-hold trajectory.

World frame (x, y horizontal, z up), SI units. ``accel`` is the commanded
acceleration u (thrust over mass); the vehicle's acceleration is u + g.
Between nodes u is held, so the position is exactly quadratic in time and
`Plan.sample` evaluates the continuous-time plan anywhere in [0, tf].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SolveStats:
    """How the plan was found.

    Attributes:
        backend: "clarabel" or "qpsolvers:<solver>".
        solver_status: the solver's own status word for the returned plan.
        build_s: formulation time of the final solve, s.
        solve_s: solver setup + solve time of the final solve, s.
        iterations: solver iterations of the final solve.
        solves: solves spent in total (more than one for tf searches).
        total_s: wall time of the whole `plan` call, s.
    """

    backend: str
    solver_status: str
    build_s: float
    solve_s: float
    iterations: int
    solves: int = 1
    total_s: float = 0.0


@dataclass(frozen=True)
class IntersampleCheck:
    """Worst violation of a position bound between (and at) nodes.

    ``violation`` is in m (0 when every bound holds in continuous time),
    ``block`` names the bound ("room", "corridor[1]", ...) and ``time``
    is when the worst violation happens, s. ``by_block`` has the worst
    violation of every bound, m.
    """

    violation: float
    block: str
    time: float
    by_block: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Plan:
    """A minimum-fuel trajectory on N zero-order-hold intervals.

    Attributes:
        t: node times (N+1,), s.
        position: (N+1, 3), m.
        velocity: (N+1, 3), m/s.
        accel: commanded acceleration u_k (N, 3), m/s^2, held on
            [t_k, t_k+1).
        sigma: thrust slack (N,), m/s^2; equals ||u_k|| when lossless.
        fuel: dt * sum(sigma), m/s.
        tf: final time, s.
        status: "optimal" or "optimal_inaccurate".
        lossless_gap: max_k (sigma_k - ||u_k||), m/s^2.
        intersample: worst continuous-time bound violation.
        stats: solve statistics.
        gravity: (3,), m/s^2.
        mission: name of the mission planned.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray
    sigma: np.ndarray
    fuel: float
    tf: float
    status: str
    lossless_gap: float
    intersample: IntersampleCheck
    stats: SolveStats
    gravity: np.ndarray
    mission: str = ""

    def __post_init__(self) -> None:
        for name in ("t", "position", "velocity", "accel", "sigma", "gravity"):
            getattr(self, name).setflags(write=False)

    @property
    def steps(self) -> int:
        """Number of intervals N."""
        return len(self.sigma)

    @property
    def dt(self) -> float:
        """Interval length, s."""
        return self.tf / self.steps

    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, ...]:
        """Exact (position, velocity, u) at times ``t``, clamped to [0, tf].

        Returns arrays of shape (..., 3). After tf the plan holds its final
        state with u = -g (hover), which is what a tracker should fly.
        """
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.tf)
        k = np.minimum((t / self.dt).astype(int), self.steps - 1)
        tau = (t - self.t[k])[..., None]
        a = self.accel[k] + self.gravity
        pos = self.position[k] + self.velocity[k] * tau + 0.5 * a * tau**2
        vel = self.velocity[k] + a * tau
        u = np.where((t >= self.tf)[..., None], -self.gravity, self.accel[k])
        return pos, vel, u

    def summary(self) -> dict[str, object]:
        """The scalar facts of the plan, JSON-ready."""
        return {
            "mission": self.mission,
            "status": self.status,
            "tf": self.tf,
            "steps": self.steps,
            "fuel": self.fuel,
            "lossless_gap": self.lossless_gap,
            "intersample_violation": self.intersample.violation,
            "intersample_block": self.intersample.block,
            "backend": self.stats.backend,
            "solves": self.stats.solves,
            "iterations": self.stats.iterations,
            "build_ms": 1e3 * self.stats.build_s,
            "solve_ms": 1e3 * self.stats.solve_s,
            "total_ms": 1e3 * self.stats.total_s,
        }
