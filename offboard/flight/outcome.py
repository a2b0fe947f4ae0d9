"""How a flight ends: a named outcome, its exit code, the exception that ends it."""

from __future__ import annotations

import enum


class Outcome(enum.Enum):
    """The result of ``offboard fly``; the value is what the summary prints."""

    COMPLETED = "completed"
    """Took off, flew the mission, held, landed and disarmed."""
    INTERRUPTED = "interrupted"
    """Ctrl-C / SIGTERM: the runner landed the vehicle and disarmed it first."""
    NO_VEHICLE = "no_vehicle"
    """No heartbeat from a vehicle before the connect deadline."""
    PREFLIGHT_FAILED = "preflight_failed"
    """No position source (``--position``), stale telemetry, estimator not
    converged, or the vehicle far from the start."""
    PLAN_INFEASIBLE = "plan_infeasible"
    """The mission, take-off or landing could not be planned."""
    MARGINS_INFEASIBLE = "margins_infeasible"
    """The mission is feasible as written (``offboard plan`` solves it) but not
    with the flight's margins (thrust margin, tilt margin, jerk limit); the
    reason gives the minimum tf under the margins, and ``offboard fly
    --stretch`` flies a fixed-tf mission at it. Nothing was armed."""
    SOLVER_FAILED = "solver_failed"
    """The solver stopped without an answer while planning the flight (the
    mission, a diagnosis, the minimum-tf search, take-off or landing): no
    plan to fly, nothing armed. Exit code 3, as ``offboard plan``'s."""
    OFFBOARD_REJECTED = "offboard_rejected"
    """The vehicle refused OFFBOARD within the deadline."""
    ARM_REJECTED = "arm_rejected"
    """The vehicle refused to arm within the deadline."""
    TELEMETRY_LOST = "telemetry_lost"
    """No telemetry for more than the silence limit (0.5 s) in flight."""
    ESTIMATOR_STALE = "estimator_stale"
    """No accepted position fix (of the source chosen) for longer than the
    estimator allows."""
    OFFBOARD_LOST = "offboard_lost"
    """The vehicle left OFFBOARD (its failsafe, or a pilot) during the flight."""
    TRACKING_DIVERGED = "tracking_diverged"
    """The position error against the plan exceeded the limit."""
    REPLAN_FAILED = "replan_failed"
    """In-flight replanning was rejected too often in a row (``--replan``): the
    runner held where the vehicle was, landed and disarmed."""
    TAKEN_OVER = "taken_over"
    """Found flying (a runner restarted mid-flight): took it over, landed, disarmed."""
    DISARM_FAILED = "disarm_failed"
    """Landed, but the vehicle did not disarm within the deadline."""
    VEHICLE_PARAMS_FAILED = "vehicle_params_failed"
    """``--vehicle px4``: the vehicle did not answer a parameter read
    (MPC_THR_HOVER, MC_ROLL_P, MC_PITCH_P) within the deadline, or answered
    a value that cannot be flown; nothing was armed."""

    @property
    def exit_code(self) -> int:
        """0 completed, 130 interrupted (as for SIGINT), 3 solver_failed, else 1.

        3 is ``offboard plan``'s code for solver trouble.
        """
        codes = {Outcome.COMPLETED: 0, Outcome.INTERRUPTED: 130,
                 Outcome.SOLVER_FAILED: 3}  # fmt: skip
        return codes.get(self, 1)


class FlightEnded(Exception):
    """Raised inside the session to end the flight with ``outcome`` (and why)."""

    def __init__(self, outcome: Outcome, reason: str):
        super().__init__(reason)
        self.outcome = outcome
        self.reason = reason
