"""What a flight did: kept tick by tick (`FlightLog`), ended as a `FlightSummary`.

The summary is a frozen value; `FlightSummary.to_json` gives the JSON
object ``offboard fly --json`` prints (keys and their order are part of
the command line's contract), `FlightSummary.text_lines` the human form.
Errors are m, times s (vehicle time), fuel m/s (``dt * sum |u|``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from offboard.flight.outcome import Outcome
from offboard.guidance.tracking_error import ErrorStats


@dataclass(frozen=True)
class LoopSummary:
    """Timing of the setpoint loop (vehicle time), None before two setpoints.

    Attributes:
        ticks: setpoints sent.
        rate_hz: achieved setpoints per vehicle second.
        jitter_ms: standard deviation of the send interval, ms.
        late_mean_ms, late_max_ms: lateness of a tick against its schedule.
        overruns: ticks later than one period.
        tick_cost_median_ms: median wall cost of a tick's work, ms.
    """

    ticks: int
    rate_hz: float | None = None
    jitter_ms: float | None = None
    late_mean_ms: float | None = None
    late_max_ms: float | None = None
    overruns: int | None = None
    tick_cost_median_ms: float | None = None

    def to_json(self) -> dict[str, float]:
        """``{"ticks": n}`` alone before two setpoints, else every field."""
        out = {"ticks": float(self.ticks)}
        if self.rate_hz is None:
            return out
        return out | {
            "rate_hz": self.rate_hz,
            "jitter_ms": self.jitter_ms,
            "late_mean_ms": self.late_mean_ms,
            "late_max_ms": self.late_max_ms,
            "overruns": float(self.overruns or 0),
            "tick_cost_median_ms": self.tick_cost_median_ms,
        }

    @classmethod
    def from_json(cls, doc: Mapping[str, float]) -> LoopSummary:
        """The inverse of `to_json`."""
        if "rate_hz" not in doc:
            return cls(int(doc["ticks"]))
        return cls(
            ticks=int(doc["ticks"]), rate_hz=doc["rate_hz"],
            jitter_ms=doc["jitter_ms"], late_mean_ms=doc["late_mean_ms"],
            late_max_ms=doc["late_max_ms"], overruns=int(doc["overruns"]),
            tick_cost_median_ms=doc["tick_cost_median_ms"],
        )  # fmt: skip


@dataclass
class LoopStats:
    """Timing of the setpoint loop, in vehicle time, one tick at a time."""

    ticks: int = 0
    overruns: int = 0
    late_s: list[float] = field(default_factory=list)
    sent_t: list[float] = field(default_factory=list)
    cost_s: list[float] = field(default_factory=list)

    def add(self, scheduled_t: float, sent_t: float, cost_s: float, period: float):
        """One tick: when it was due, when it went out (vehicle s), its wall cost."""
        self.ticks += 1
        self.late_s.append(sent_t - scheduled_t)
        self.sent_t.append(sent_t)
        self.cost_s.append(cost_s)
        if sent_t - scheduled_t > period:
            self.overruns += 1

    def summary(self) -> LoopSummary:
        """Achieved rate (Hz), jitter (std of the send interval, ms), lateness."""
        if len(self.sent_t) < 2:
            return LoopSummary(self.ticks)
        intervals = np.diff(self.sent_t)
        span = self.sent_t[-1] - self.sent_t[0]
        return LoopSummary(
            ticks=self.ticks,
            rate_hz=(len(self.sent_t) - 1) / span if span > 0 else math.nan,
            jitter_ms=1e3 * float(np.std(intervals)),
            late_mean_ms=1e3 * float(np.mean(self.late_s)),
            late_max_ms=1e3 * float(np.max(self.late_s)),
            overruns=self.overruns,
            tick_cost_median_ms=1e3 * float(np.median(self.cost_s)),
        )


@dataclass(frozen=True)
class FlightSummary:
    """How one flight went.

    Attributes:
        outcome: how it ended.
        reason: why (empty when completed).
        mission, profile: what was flown on which vehicle profile.
        flight_time_s: armed to disarmed, vehicle s (NaN if never both).
        tracking_rms_m, tracking_max_m: error against the plan in the
            mission segment, m.
        flight_rms_m, flight_max_m: the same over the whole flight, m.
        final_error_m: distance to the mission's final position in the hold, m.
        arrival_error_m: the error at the start of the hold, m.
        fuel_used: ``sum |u| dt`` over the mission segment, m/s.
        fuel_planned: the mission plan's fuel, m/s.
        segments: the flight plan's segment names, in order.
        loop: the setpoint loop's timing.
        takeover: the vehicle was found flying and taken over.
        replan: in-flight replanning's own summary, or None without it.
        rejected: refused input by kind (``decode``, ``input``) and reason.
        position_source: what the position came from, ``"mocap"`` or
            ``"vehicle"`` (`offboard.flight.position_source`); None when the
            flight ended before one was chosen.
        link: the protocol flown over, ``"mavlink"`` or ``"crtp"``
            (`offboard.flight.link.LinkKind`).
        segment_max_m: the largest error against the plan in each segment
            flown, m (``takeoff``, ``mission``, ``hold``, ``land``; not the
            touchdown, whose reference sinks below the floor by design).
    """

    outcome: Outcome
    reason: str
    mission: str
    profile: str
    flight_time_s: float
    tracking_rms_m: float
    tracking_max_m: float
    flight_rms_m: float
    flight_max_m: float
    final_error_m: float
    arrival_error_m: float
    fuel_used: float
    fuel_planned: float
    segments: tuple[str, ...]
    loop: LoopSummary
    takeover: bool = False
    replan: Mapping[str, object] | None = None
    rejected: Mapping[str, Mapping[str, int]] = field(default_factory=dict)
    position_source: str | None = None
    link: str | None = None
    segment_max_m: Mapping[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, object]:
        """The JSON object of ``offboard fly --json`` (``outcome`` first)."""
        out: dict[str, object] = {
            "outcome": self.outcome.value,
            "reason": self.reason,
            "mission": self.mission,
            "profile": self.profile,
            "flight_time_s": self.flight_time_s,
            "tracking_rms_m": self.tracking_rms_m,
            "tracking_max_m": self.tracking_max_m,
            "flight_rms_m": self.flight_rms_m,
            "flight_max_m": self.flight_max_m,
            "final_error_m": self.final_error_m,
            "arrival_error_m": self.arrival_error_m,
            "fuel_used": self.fuel_used,
            "fuel_planned": self.fuel_planned,
            "segments": list(self.segments),
            "loop": self.loop.to_json(),
            "takeover": self.takeover,
        }
        if self.replan is not None:
            out["replan"] = dict(self.replan)
        out["rejected"] = {k: dict(v) for k, v in self.rejected.items()}
        out["position_source"] = self.position_source
        out["link"] = self.link
        out["segment_max_m"] = dict(self.segment_max_m)
        return out

    def text_lines(self) -> list[str]:
        """``key value`` lines, the keys of `to_json` aligned."""
        return [f"{key:16s} {value}" for key, value in self.to_json().items()]


@dataclass
class FlightLog:
    """Everything the summary needs, filled in as the flight goes."""

    mission: str
    profile: str
    mission_error: ErrorStats = field(default_factory=ErrorStats)
    flight_error: ErrorStats = field(default_factory=ErrorStats)
    loop: LoopStats = field(default_factory=LoopStats)
    fuel_used: float = 0.0
    fuel_planned: float = math.nan
    final_error_m: float = math.nan
    arrival_error_m: float = math.nan
    armed_t: float | None = None
    disarmed_t: float | None = None
    reason: str = ""
    segments: list[str] = field(default_factory=list)
    position_source: str | None = None
    link: str | None = None
    segment_max_m: dict[str, float] = field(default_factory=dict)
    _fuel_tick: tuple[float, float] | None = None

    def add_tick(
        self,
        ft: float,
        segment: str,
        error_m: float,
        u_norm: float,
        final_error_m: float,
    ) -> None:
        """One flight tick at flight time ``ft`` (s) in ``segment``.

        Args:
            ft: flight time, s.
            segment: the segment flown.
            error_m: the position error against the reference, m.
            u_norm: ``|u|`` commanded, m/s^2.
            final_error_m: the estimate's distance to the mission's final
                position, m (kept during the hold).
        """
        self.flight_error.add(error_m)
        if segment != "touchdown":  # its reference sinks below the floor by design
            worst = self.segment_max_m.get(segment, 0.0)
            self.segment_max_m[segment] = max(worst, error_m)
        if segment == "mission":
            self.mission_error.add(error_m)
        self._add_fuel(ft, segment == "mission", u_norm)
        if segment == "hold":
            if math.isnan(self.arrival_error_m):
                self.arrival_error_m = error_m  # at the mission's end
            self.final_error_m = final_error_m

    def _add_fuel(self, ft: float, in_mission: bool, u_norm: float) -> None:
        """Fuel used: each mission tick's ``|u|`` held until the next tick (s).

        Integrated over the real tick spacing, so a late tick (a loaded
        machine) does not drop the fuel it used.
        """
        last = self._fuel_tick
        if last is not None:
            self.fuel_used += last[1] * (ft - last[0])
        self._fuel_tick = (ft, u_norm) if in_mission else None

    def summary(
        self,
        outcome: Outcome,
        takeover: bool = False,
        replan: Mapping[str, object] | None = None,
        rejected: Mapping[str, Mapping[str, int]] | None = None,
    ) -> FlightSummary:
        """The flight's summary as it stands."""
        flight_time = math.nan
        if self.armed_t is not None:
            end = self.disarmed_t if self.disarmed_t is not None else math.nan
            flight_time = end - self.armed_t
        return FlightSummary(
            outcome=outcome,
            reason=self.reason,
            mission=self.mission,
            profile=self.profile,
            flight_time_s=flight_time,
            tracking_rms_m=self.mission_error.rms,
            tracking_max_m=self.mission_error.max,
            flight_rms_m=self.flight_error.rms,
            flight_max_m=self.flight_error.max,
            final_error_m=self.final_error_m,
            arrival_error_m=self.arrival_error_m,
            fuel_used=self.fuel_used,
            fuel_planned=self.fuel_planned,
            segments=tuple(self.segments),
            loop=self.loop.summary(),
            takeover=takeover,
            replan=replan,
            rejected=rejected or {},
            position_source=self.position_source,
            link=self.link,
            segment_max_m=dict(self.segment_max_m),
        )
