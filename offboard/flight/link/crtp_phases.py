"""The phases' vehicle actions over CRTP (a Crazyflie through cflib).

The legacy commander has no OFFBOARD mode and no arming: a Crazyflie 2
arms itself, and its thrust is locked at boot until a setpoint with thrust
0 arrives (``shared/notes/crtp.md`` §6). So:

- connect: cflib's ``open_link``, then every parameter read
  (``fully_connected``), then the two 100 Hz log blocks started and heard
  (the vehicle clock), all within ``connect_timeout_s`` wall s: cflib has
  no deadline of its own over UDP, this is it (NO_VEHICLE, naming what was
  missing; a refused connect, e.g. nothing listening or no Crazyradio, at
  once with cflib's reason);
- start: the battery checked (`MIN_BATTERY_V` at rest, PREFLIGHT_FAILED),
  then zero setpoints (level, thrust 0) for ``prestream_s``: the first
  releases the thrust lock, as on the real vehicle;
- finish: zero setpoints until the log shows the motors stopped
  (``stabilizer.thrust`` 0) within ``mode_timeout_s`` (DISARM_FAILED);
  closing the link then sends cflib's own zero setpoint;
- abandon: after a fault no more setpoints. The Crazyflie's watchdog takes
  over: 0.5 s without a setpoint it levels out (thrust kept), after 2 s it
  cuts the motors and locks. The runner keeps the link up, listening, until
  the motors stop or `WATCHDOG_WAIT_S` has passed, so that closing the
  link (whose zero setpoint would cut the motors at once) does not
  pre-empt the level-out; a lost link needs no wait (there is nothing to
  send over it). No NAV_LAND: CRTP has none.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from offboard.flight.link import Idle
from offboard.flight.link.crtp_link import CrtpLink
from offboard.flight.link.crtp_telemetry import LOG_BLOCKS, LOG_PERIOD_MS
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.session import Session

MIN_BATTERY_V = 3.6
"""A resting 1S LiPo below this (about 10 % charge) does not take off, V."""
WATCHDOG_WAIT_S = 2.5
"""Vehicle s after a fault the link stays up for the watchdog's cut (2 s)."""
MIN_SAMPLES = 3
"""Samples of each log block heard before the connect is done."""


class CrtpPhases:
    """The vehicle actions of a flight over one `CrtpLink`."""

    takes_over = False

    def __init__(
        self, session: Session, link: CrtpLink, progress: Callable[[str], None]
    ):
        self.session = session
        self.link = link
        self.progress = progress

    def connect(self) -> None:
        """Open the link, read the parameters, start and hear the logs.

        Raises:
            FlightEnded: NO_VEHICLE (refused, lost, or not within the
                deadline), PREFLIGHT_FAILED (a log block the vehicle lacks),
                INTERRUPTED.
        """
        link, limit = self.link, self.session.config.connect_timeout_s
        end = time.monotonic() + limit
        link.open()
        self._wait(lambda: link.fully_connected, end, "its parameters not all read")
        try:
            link.start_logs()
        except ValueError as exc:
            raise FlightEnded(Outcome.PREFLIGHT_FAILED, f"{link.uri}: {exc}") from None
        samples = link.telemetry.samples
        heard = lambda: min(samples.values()) >= MIN_SAMPLES  # noqa: E731
        self._wait(heard, end, f"no log data ({dict(samples)} samples)")
        blocks = ", ".join(f"{n} ({len(v)} floats)" for n, v in LOG_BLOCKS.items())
        self.progress(
            f"connected to {link.uri} over CRTP: TOCs in "
            f"{1e3 * (link.connected_s or 0.0):.0f} ms, parameters in "
            f"{1e3 * (link.params_s or 0.0):.0f} ms; logging {blocks} every "
            f"{LOG_PERIOD_MS} ms"
        )

    def _wait(self, done: Callable[[], bool], end: float, missing: str) -> None:
        link, session = self.link, self.session
        while not done():
            if link.failure is not None or link.lost is not None:
                why = link.failure or link.lost
                raise FlightEnded(Outcome.NO_VEHICLE, f"{link.uri}: {why}")
            if time.monotonic() > end:
                limit = session.config.connect_timeout_s
                raise FlightEnded(
                    Outcome.NO_VEHICLE,
                    f"no answer from {link.uri} within {limit:g} s ({missing}; "
                    "cflib waits forever over UDP, the runner does not)",
                )
            if session.stop.is_set():
                raise FlightEnded(Outcome.INTERRUPTED, "interrupted while connecting")
            session.receive(0.05)

    def start(self, idle: Idle) -> None:
        """Battery checked, thrust lock released with zero setpoints.

        Raises:
            FlightEnded: PREFLIGHT_FAILED (battery low), or a fault.
        """
        vbat = self.link.state.battery_v
        if vbat is not None and vbat < MIN_BATTERY_V:
            raise FlightEnded(
                Outcome.PREFLIGHT_FAILED,
                f"battery {vbat:.2f} V at rest: below {MIN_BATTERY_V} V, charge it",
            )
        s = self.session
        s.tick_until(lambda t: False, s.config.prestream_s, None, "", idle)
        self.progress(
            f"unlocked with zero setpoints for {s.config.prestream_s:g} s (battery "
            f"{vbat or float('nan'):.2f} V); no arming over CRTP"
        )

    def finish(self, idle: Idle) -> None:
        """Zero setpoints until the motors have stopped.

        Raises:
            FlightEnded: DISARM_FAILED, or a fault.
        """
        state = self.link.state
        self.session.tick_until(lambda t: not state.armed,
                                self.session.config.mode_timeout_s,
                                Outcome.DISARM_FAILED, "motors not stopped",
                                idle)  # fmt: skip

    def abandon(self) -> None:
        """Stop streaming; keep listening while the watchdog levels out and cuts."""
        link, state = self.link, self.link.state
        if link.lost is not None or not link.fully_connected or not state.armed:
            return
        self.progress(
            "stopped streaming: the Crazyflie's watchdog levels out after 0.5 s "
            "and cuts the motors after 2 s"
        )
        try:
            self.session.tick_until(lambda t: not state.armed, WATCHDOG_WAIT_S,
                                    None, "")  # fmt: skip
        except FlightEnded:
            pass  # the link went quiet meanwhile: nothing more to wait for
