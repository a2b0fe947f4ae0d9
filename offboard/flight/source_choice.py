"""The preflight's choice of position source, measured and tuned to.

`choose_source` runs the session's ticks until the `PositionFixes` of
the vehicle state decide (`offboard.flight.position_source`: the rules of
``--position``), within the preflight deadline; measures the chosen
stream's first fixes (rate, latency, spread:
`offboard.guidance.source_tuning`), restarts the estimator with the
settings they call for and hands it the stream's fixes kept so far. The
`SourceChoice` says what was chosen, for the progress line, the summary
and the recording's metadata.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.position_source import PositionSource, source_of
from offboard.flight.session import Session
from offboard.guidance.estimation import ObserverParams
from offboard.guidance.source_tuning import FixStatistics, measure_fixes, source_params

TAKES = {
    PositionSource.AUTO: "motion-capture ODOMETRY, else the vehicle's own estimate"
    " (LOCAL_POSITION_NED, ODOMETRY)",
    PositionSource.MOCAP: "motion-capture ODOMETRY (estimator type MOCAP)",
    PositionSource.VEHICLE: "the vehicle's own estimate (LOCAL_POSITION_NED, "
    "ODOMETRY of its estimator)",
}
"""What each ``--position`` choice accepts, for the message when none came."""


@dataclass(frozen=True)
class SourceChoice:
    """The position source a flight fuses.

    Attributes:
        asked: the ``--position`` choice.
        source: MOCAP or VEHICLE.
        stream: the stream fused (``ODOMETRY/MOCAP``, ``LOCAL_POSITION_NED``, ...).
        stats: its first fixes measured.
        params: the estimator's settings for it.
    """

    asked: PositionSource
    source: PositionSource
    stream: str
    stats: FixStatistics
    params: ObserverParams

    @property
    def noise_from(self) -> str:
        """Where the measurement noise came from: ``setting`` or ``measured``."""
        return "setting" if self.source is PositionSource.MOCAP else "measured"

    def to_json(self) -> dict[str, object]:
        """The stream and its figures (the recording's ``position_stream``)."""
        return {"stream": self.stream, **self.stats.to_json(),
                "measurement_std_m": self.params.measurement_std,
                "measurement_std_from": self.noise_from,
                "max_fix_delay_s": self.params.max_fix_delay_s}  # fmt: skip

    def describe(self) -> str:
        """The progress line."""
        s = self.stats
        return (
            f"position source: {self.source.value} ({self.stream}, --position "
            f"{self.asked.value}): {s.rate_hz:.0f} Hz, latency "
            f"{1e3 * s.latency_s:.0f} ms, noise "
            f"{1e3 * self.params.measurement_std:.1f} mm ({self.noise_from})"
        )


def choose_source(session: Session, timeout_s: float) -> SourceChoice:
    """Choose the position stream, measure it, restart the estimator on it.

    Args:
        session: the flight's, connected.
        timeout_s: the preflight deadline, vehicle s.

    Raises:
        FlightEnded: PREFLIGHT_FAILED when no stream ``--position`` accepts
            gave enough fixes in time (naming the streams heard); or a
            fault of the session.
    """
    positions = session.vehicle.state.positions
    session.tick_until(lambda t: positions.decide(t) is not None, timeout_s, None, "")
    stream = positions.stream
    if not positions.decided or stream is None:
        heard = positions.counts() or "no position stream"
        raise FlightEnded(
            Outcome.PREFLIGHT_FAILED,
            f"no position source within {timeout_s:g} s: --position "
            f"{positions.choice.value} takes {TAKES[positions.choice]}; "
            f"heard {heard}",
        )
    fixes = positions.history(stream)
    stats = measure_fixes(
        np.array([f.t for f in fixes]), np.array([f.received_t for f in fixes]),
        np.array([f.position_world for f in fixes]),
    )  # fmt: skip
    source = source_of(stream)
    params = source_params(stats, measured_noise=source is PositionSource.VEHICLE)
    session.restart_observer(params)
    positions.replay()
    return SourceChoice(positions.choice, source, stream, stats, params)
