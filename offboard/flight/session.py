"""The setpoint loop on the vehicle's clock, and the faults that end a flight.

A `Session` ticks at ``rate_hz`` setpoints per *vehicle* second (the clock
follows the telemetry's stamps, `offboard.flight.link.vehicle_clock`, so an
accelerated SITL is flown as well as a real vehicle). Each tick, in order:
fuse the position fixes that arrived (of the chosen stream,
`offboard.flight.position_source`), check the faults, stop if the
phase is done or over its deadline, send the setpoint, feed the commanded
acceleration to the estimator, account the loop's timing, send the
heartbeat when due, then run the caller's after-tick hook (replanning).

The vehicle is any `offboard.flight.link.Link` (MAVLink or CRTP). Faults --
the link lost or telemetry silent for ``telemetry_timeout_s``, and in
flight no fix for ``stale_limit_s`` or the vehicle no longer flying our
setpoints (out of OFFBOARD) -- raise `FlightEnded` with their `Outcome`;
the runner decides what follows.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np

from offboard.flight.config import FlyConfig
from offboard.flight.link import Link
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.position_source import source_of
from offboard.flight.summary import FlightLog
from offboard.guidance.estimation import (
    Estimate,
    ObserverParams,
    VelocityObserver,
    vehicle_accel_world,
)
from offboard.guidance.step import Setpoint

RETRY_S = 0.5
"""A command is sent again every this many vehicle s until it takes effect."""

LINK_SILENT_SLACK_S = 0.1
"""A stale estimate with the telemetry silent since about the last fix (within
this, s: the fix's latency) is the link's loss: it waits this much longer for
the telemetry timeout, so the outcome names the cause (the fix is stamped
before it is sent, so its age passes the limit a latency before the silence)."""

SetpointSource = Callable[[float], Setpoint]
"""The setpoint at vehicle time t (s)."""


class Session:
    """The tick loop of one flight over one `Link`.

    Attributes:
        vehicle: the link and the vehicle's state.
        observer: the velocity observer fused from the position fixes.
        in_flight: the flight phase is on (stale estimates and mode changes
            are faults; the estimator's input is the command, not rest).
        after_tick: called ``(t, period)`` after every setpoint tick.
        receivers: called after every receive (other sockets, e.g. a target).
    """

    def __init__(
        self,
        config: FlyConfig,
        vehicle: Link,
        log: FlightLog,
        stop: threading.Event,
        gravity_world: np.ndarray,
    ):
        self.config = config
        self.vehicle = vehicle
        self.log = log
        self.stop = stop
        self.observer = VelocityObserver(ObserverParams())
        self.in_flight = False
        self.after_tick: Callable[[float, float], None] | None = None
        self.receivers: list[Callable[[], None]] = []
        self._gravity = gravity_world
        self._last_u = np.zeros(3)

    @property
    def period(self) -> float:
        """Setpoint interval, vehicle s."""
        return 1.0 / self.config.rate_hz

    def now(self, clock_now: float | None = None) -> float:
        """Vehicle time now: the clock, never behind the newest fused fix."""
        now = self.vehicle.state.clock.now() if clock_now is None else clock_now
        return max(now, self.observer.t or now)

    def yaw(self) -> float:
        """The vehicle's yaw, world, rad (0 until it is heard)."""
        return self.vehicle.state.yaw_world or 0.0

    def estimate(self, t: float) -> Estimate:
        """The estimate at vehicle time ``t`` (the observer initialised)."""
        return self.observer.estimate(t)

    def estimate_ready(self, t: float) -> bool:
        """A converged, fresh estimate at ``t``."""
        est = self.observer.estimate(t) if self.observer.initialized else None
        return est is not None and est.converged and not est.stale

    def restart_observer(self, params: ObserverParams) -> None:
        """A new observer tuned by ``params``; it starts on the next fix."""
        self.observer = VelocityObserver(params)

    def receive(self, timeout_s: float) -> None:
        """Take the vehicle's telemetry (and the receivers' input) for ``timeout_s``."""
        self.vehicle.receive(timeout_s)
        for receiver in self.receivers:
            receiver()

    def tick_until(
        self,
        done: Callable[[float], bool],
        timeout_s: float,
        outcome: Outcome | None,
        reason: str,
        setpoint: SetpointSource | None = None,
    ) -> None:
        """Run setpoint ticks until ``done(t)``; after ``timeout_s`` end the flight.

        With ``outcome`` None the timeout is simply the end of the phase.
        Without ``setpoint`` the ticks only receive and check (no stream).

        Raises:
            FlightEnded: a fault, or the timeout with ``outcome``.
        """
        clock = self.vehicle.state.clock
        period = self.period
        self.receive(0.0)  # what queued while the last phase planned: a fresh clock
        start = clock.now()
        t = math.ceil(start / period) * period
        while True:
            self.receive(min(clock.wall_until(t), 0.02))
            now = clock.now()
            if now < t:
                continue
            scheduled, t = t, t + period * max(1, math.floor((now - t) / period) + 1)
            wall0 = time.perf_counter()
            self._ingest_fixes()
            t_now = self.now(now)
            self._check_faults(t_now)
            if done(t_now):
                return
            if t_now - start > timeout_s:
                if outcome is None:
                    return
                raise FlightEnded(outcome, f"{reason} within {timeout_s:g} s")
            if setpoint is not None:
                sp = setpoint(t_now)
                self._last_u = sp.u_world
                self.vehicle.send_setpoint(t_now, sp)
            if self.observer.initialized:  # the input from now on: this command
                self.observer.predict(t_now, self._accel())
            if setpoint is not None:
                cost = time.perf_counter() - wall0
                self.log.loop.add(scheduled, t_now, cost, period)
            self.vehicle.heartbeat(t_now)
            if setpoint is not None and self.after_tick is not None:
                self.after_tick(t_now, period)

    def _ingest_fixes(self) -> None:
        for fix in self.vehicle.state.take_fixes():
            if not self.observer.initialized:
                self.observer.initialize(fix.t, fix.position_world)
                continue
            self.observer.update(fix.t, fix.position_world)

    def _accel(self) -> np.ndarray:
        """The observer's input: u + g in flight, zero while resting on the ground."""
        if not self.in_flight and self.vehicle.state.landed is not False:
            return np.zeros(3)
        return vehicle_accel_world(self._last_u, self._gravity)

    def _check_faults(self, t: float) -> None:
        c, state = self.config, self.vehicle.state
        if self.stop.is_set() and self.log.armed_t is None:
            raise FlightEnded(Outcome.INTERRUPTED, "interrupted before take-off")
        lost = self.vehicle.link_lost()
        if lost is not None:
            raise FlightEnded(Outcome.TELEMETRY_LOST, lost)
        silent = t - (state.last_telemetry_t or 0.0)
        if silent > c.telemetry_timeout_s:
            raise FlightEnded(
                Outcome.TELEMETRY_LOST, f"no telemetry for {silent:.3f} s"
            )
        if not self.in_flight:
            return
        age = self.observer.estimate(t).age_s
        link_silent = silent >= age - LINK_SILENT_SLACK_S  # nothing since the fix
        if age > c.stale_limit_s + (LINK_SILENT_SLACK_S if link_silent else 0.0):
            stream = state.positions.stream
            source = source_of(stream).value if stream else "position"
            why = f"no {source} fix for {age:.3f} s"
            raise FlightEnded(Outcome.ESTIMATOR_STALE, why)
        why = self.vehicle.control_lost()
        if why is not None:
            raise FlightEnded(Outcome.OFFBOARD_LOST, why)
