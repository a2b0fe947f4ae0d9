"""How a swarm flight went: one `SwarmSummary` of every vehicle's flight.

`SwarmSummary.to_json` is the JSON object ``offboard swarm --json`` prints
(keys and their order are part of the command line's contract); the
swarm's `Outcome` (and so its exit code) is `SwarmSummary.outcome`.
Distances are m, times s.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from offboard.flight.outcome import Outcome
from offboard.flight.summary import FlightSummary


@dataclass(frozen=True)
class MissingFlight:
    """A vehicle whose runner process ended without a summary (it died)."""

    outcome: str = "runner_died"
    reason: str = ""

    def to_json(self) -> dict[str, object]:
        """``{"outcome": ..., "reason": ...}``."""
        return {"outcome": self.outcome, "reason": self.reason}


VehicleResult = FlightSummary | MissingFlight
"""What a vehicle's runner reported."""


def _value(result: VehicleResult) -> str:
    """The outcome's word (``completed``, ``telemetry_lost``, ``runner_died``)."""
    o = result.outcome
    return o.value if isinstance(o, Outcome) else o


@dataclass(frozen=True)
class SwarmSummary:
    """A swarm flight.

    Attributes:
        completed: every vehicle completed its flight.
        reason: why the others were landed (empty when completed).
        swarm: the swarm file's name.
        vehicles: the vehicles' names, in the file's order.
        planner: how the swarm was planned (method, iterations, separation).
        min_separation_required_m: the swarm file's minimum separation, m.
        min_separation_flown_m: the closest approach flown in the common
            mission window, m (NaN if it never formed).
        separation: the closest approaches (`offboard.swarm.separation`).
        per_vehicle: each vehicle's own result, by name.
        recording: the ``swarm.rrd`` written, if any.
    """

    completed: bool
    reason: str
    swarm: str
    vehicles: tuple[str, ...]
    planner: Mapping[str, object]
    min_separation_required_m: float
    min_separation_flown_m: float
    separation: Mapping[str, object]
    per_vehicle: Mapping[str, VehicleResult]
    recording: str | None = None

    @property
    def outcome(self) -> Outcome:
        """COMPLETED, INTERRUPTED after Ctrl-C, else the first vehicle's failure.

        A runner that died without a summary counts as TELEMETRY_LOST.
        """
        if self.completed:
            return Outcome.COMPLETED
        if self.reason == "interrupted":
            return Outcome.INTERRUPTED
        for result in self.per_vehicle.values():
            if isinstance(result, FlightSummary):
                if result.outcome is not Outcome.COMPLETED:
                    return result.outcome
        return Outcome.TELEMETRY_LOST

    @property
    def exit_code(self) -> int:
        """0 when every vehicle completed, 130 after Ctrl-C, else 1."""
        return self.outcome.exit_code

    def _per(self, value) -> dict[str, object]:
        return {
            n: value(r) if isinstance(r, FlightSummary) else None
            for n, r in self.per_vehicle.items()
        }

    def to_json(self) -> dict[str, object]:
        """The JSON object of ``offboard swarm --json``."""
        out: dict[str, object] = {
            "outcome": "completed" if self.completed else "failed",
            "reason": self.reason,
            "swarm": self.swarm,
            "vehicles": list(self.vehicles),
            "planner": dict(self.planner),
            "min_separation_required_m": self.min_separation_required_m,
            "min_separation_flown_m": self.min_separation_flown_m,
            "separation": dict(self.separation),
            "tracking_rms_m": self._per(lambda r: r.tracking_rms_m),
            "tracking_max_m": self._per(lambda r: r.tracking_max_m),
            "rate_hz": self._per(lambda r: r.loop.rate_hz),
            "tick_cost_median_ms": self._per(lambda r: r.loop.tick_cost_median_ms),
            "per_vehicle": {n: r.to_json() for n, r in self.per_vehicle.items()},
        }
        if self.recording is not None:
            out["recording"] = self.recording
        return out

    def text_lines(self) -> list[str]:
        """The swarm's ``key value`` lines, then one line per vehicle."""
        doc = self.to_json()
        per = doc.pop("per_vehicle")
        lines = [f"{k:26s} {v}" for k, v in doc.items()]
        for name, s in per.items():  # type: ignore[union-attr]
            lines.append(f"{name}: " + ", ".join(f"{k} {v}" for k, v in s.items()))
        return lines

    def human_lines(self) -> list[str]:
        """The short form ``offboard swarm`` prints: separation, then per vehicle."""
        planned = self.planner.get("min_separation_planned_m", math.nan)
        lines = [
            f"swarm            {self.swarm}: "
            + f"{'completed' if self.completed else 'failed'} {self.reason}".rstrip(),
            f"separation       flown {self.min_separation_flown_m:.3f} m, "
            f"planned {planned:.3f} m, "
            f"required {self.min_separation_required_m:.3f} m",
        ]
        for name, r in self.per_vehicle.items():
            flown = isinstance(r, FlightSummary)
            rms = r.tracking_rms_m if flown else math.nan
            worst = r.tracking_max_m if flown else math.nan
            rate = r.loop.rate_hz if flown and r.loop.rate_hz is not None else math.nan
            lines.append(f"{name:16s} {_value(r):12s} tracking rms {rms:.3f} m max "
                         f"{worst:.3f} m, {rate:.1f} setpoints/s")  # fmt: skip
        return lines
