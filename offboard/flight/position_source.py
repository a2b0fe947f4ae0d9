"""Where the runner's position comes from: the choice, and the fixes of it.

Two kinds of position reach the guidance process (``offboard fly
--position auto|mocap|vehicle``):

- **mocap**: motion capture sent to guidance as MAVLink ODOMETRY with the
  MOCAP estimator type (the thesis' Vicon; the emulator's component 197);
- **vehicle**: the vehicle's own estimate, as a PX4 vehicle streams it:
  LOCAL_POSITION_NED, or ODOMETRY of any other estimator type.

`offboard.flight.link.vehicle_state` turns every accepted message of either
kind into a `PositionFix` of its *stream* (``ODOMETRY/MOCAP``,
``LOCAL_POSITION_NED``, ``ODOMETRY/VIO``, ...) and offers it here;
`PositionFixes` is the one place that keeps them and hands out the fixes
of the chosen stream only, oldest first, for the estimator to fuse. A
stream's fixes must come in stamp order: a fix not newer than the last
one of its stream is refused (`PositionFixes.offer` says so; the state
counts it for ODOMETRY as before).

The choice (`PositionFixes.decide`, asked by the runner's preflight):

- ``mocap``: the mocap stream, once it has given `MIN_FIXES` fixes;
- ``vehicle``: the first vehicle stream to give `MIN_FIXES` fixes (a PX4
  vehicle sending both LOCAL_POSITION_NED and ODOMETRY has its faster one
  taken, never both: they are the same estimate);
- ``auto``: mocap if a mocap fix arrives within ``window_s`` of the first
  question (the runner's stale limit: a stream silent that long is dead in
  flight too) and then reaches `MIN_FIXES`; otherwise, after the window,
  the vehicle's estimate as for ``vehicle``.

Times are vehicle seconds; positions world frame (z up), m.
"""

from __future__ import annotations

import enum
from collections import deque
from dataclasses import dataclass

import numpy as np

from protocol.enums import EstimatorType

MOCAP_STREAM = "ODOMETRY/MOCAP"
"""The motion-capture stream: ODOMETRY with estimator type MOCAP."""
LOCAL_POSITION_STREAM = "LOCAL_POSITION_NED"
"""The vehicle's estimate as PX4 streams it to every ground station."""
MIN_FIXES = 25
"""Fixes a stream must have given before it is chosen and measured (0.25 s
of 100 Hz motion capture, 0.5 s of a 50 Hz estimate: the spread of 23
second differences is within about 15 % of the noise)."""
HISTORY = 256
"""Fixes kept per stream (the measurement of the chosen one; 2.5 s at 100 Hz)."""
MAX_STREAMS = 8
"""Streams kept at most (a flood of odd estimator types cannot grow memory)."""


class PositionSource(enum.Enum):
    """What ``offboard fly --position`` asks for; the value is the flag's word."""

    AUTO = "auto"
    """Motion capture when it streams, else the vehicle's own estimate."""
    MOCAP = "mocap"
    """Motion-capture ODOMETRY only."""
    VEHICLE = "vehicle"
    """The vehicle's own estimate only (LOCAL_POSITION_NED, or ODOMETRY)."""


@dataclass(frozen=True)
class PositionFix:
    """One position of one stream.

    Attributes:
        t: sample time, vehicle s (the message's own stamp).
        position_world: (3,), world frame (z up), m.
        stream: the stream it belongs to (`MOCAP_STREAM`, ...).
        received_t: the vehicle clock when it arrived, s (its latency is
            ``received_t - t``).
    """

    t: float
    position_world: np.ndarray
    stream: str
    received_t: float

    @property
    def source(self) -> PositionSource:
        """MOCAP for the motion-capture stream, VEHICLE for every other."""
        return source_of(self.stream)


def source_of(stream: str) -> PositionSource:
    """The kind of position ``stream`` carries: MOCAP or VEHICLE."""
    return PositionSource.MOCAP if stream == MOCAP_STREAM else PositionSource.VEHICLE


def odometry_stream(estimator_type: int) -> str:
    """The stream of an ODOMETRY message: ``ODOMETRY/<estimator type>``."""
    try:
        return f"ODOMETRY/{EstimatorType(estimator_type).name}"
    except ValueError:
        return f"ODOMETRY/estimator {estimator_type}"


class PositionFixes:
    """Every stream's fixes; the chosen stream's handed out.

    Args:
        choice: what was asked for (``--position``).
        window_s: how long ``auto`` listens for motion capture, vehicle s.
    """

    def __init__(
        self, choice: PositionSource = PositionSource.MOCAP, window_s: float = 0.5
    ):
        self.choice = choice
        self.window_s = window_s
        mocap = choice is PositionSource.MOCAP
        self.stream: str | None = MOCAP_STREAM if mocap else None
        """The stream fused, once chosen (mocap's from the start when asked for)."""
        self.pending: deque[PositionFix] = deque(maxlen=HISTORY)
        """The chosen stream's fixes not yet taken, oldest first."""
        self._history: dict[str, deque[PositionFix]] = {}
        self._asked_t: float | None = None

    @property
    def decided(self) -> bool:
        """The stream is chosen and has given `MIN_FIXES` fixes."""
        return self.stream is not None and self.count(self.stream) >= MIN_FIXES

    def offer(self, fix: PositionFix) -> bool:
        """Keep ``fix``; False (and dropped) if not newer than its stream's last."""
        history = self._history.get(fix.stream)
        if history is None:
            if len(self._history) >= MAX_STREAMS:
                return True  # not kept; nothing wrong with the fix itself
            history = self._history[fix.stream] = deque(maxlen=HISTORY)
        if history and fix.t <= history[-1].t:
            return False
        history.append(fix)
        if fix.stream == self.stream:
            self.pending.append(fix)
        return True

    def decide(self, t: float) -> str | None:
        """The chosen stream at vehicle time ``t`` (s), or None while undecided.

        From the decision on, `take` hands out the chosen stream's new fixes
        (`replay` those kept before it).
        """
        if self._asked_t is None:
            self._asked_t = t
        if not self.decided:
            found = self._pick(t - self._asked_t >= self.window_s)
            if found is not None:
                self.stream = found
        return self.stream if self.decided else None

    def _pick(self, window_over: bool) -> str | None:
        """The stream the rules choose now (see the module docstring)."""
        mocap = self.count(MOCAP_STREAM)
        if self.choice is PositionSource.MOCAP:
            return MOCAP_STREAM
        if self.choice is PositionSource.AUTO and (mocap or not window_over):
            return MOCAP_STREAM if mocap >= MIN_FIXES else None
        ready = [
            s
            for s, fixes in self._history.items()
            if s != MOCAP_STREAM and len(fixes) >= MIN_FIXES
        ]
        return max(ready, key=self.count, default=None)

    def replay(self) -> None:
        """Hand out the chosen stream's kept fixes again (a new observer's start)."""
        self.pending.clear()
        if self.stream is not None:
            self.pending.extend(self._history.get(self.stream, ()))

    def take(self) -> list[PositionFix]:
        """The chosen stream's fixes since the last call, oldest first."""
        out = list(self.pending)
        self.pending.clear()
        return out

    def count(self, stream: str) -> int:
        """Fixes of ``stream`` kept (at most `HISTORY`)."""
        return len(self._history.get(stream, ()))

    def history(self, stream: str) -> tuple[PositionFix, ...]:
        """The fixes of ``stream`` kept, oldest first."""
        return tuple(self._history.get(stream, ()))

    def counts(self) -> dict[str, int]:
        """Fixes kept per stream heard (for the messages when nothing is chosen)."""
        return {s: len(f) for s, f in sorted(self._history.items())}
