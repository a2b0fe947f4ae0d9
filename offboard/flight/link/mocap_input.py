"""Motion capture on a socket of its own: ``offboard fly --mocap udpin:HOST:PORT``.

Over MAVLink the motion capture comes on the vehicle's link (ODOMETRY with
estimator type MOCAP, `offboard.flight.link.vehicle_state`). A Crazyflie speaks
CRTP, so in a lab the mocap system streams to the offboard computer
instead: the same ODOMETRY, on the UDP endpoint ``--mocap`` names (the
emulator's ``sitl --mocap-out``). `MocapInput` reads it and

- forwards every accepted fix at once to the vehicle as external position
  (`offboard.flight.link.extpos_forward`), from its reader thread, at the mocap's
  rate; and
- hands the fixes to the tick thread (`receive`, a session receiver), which
  offers them to the vehicle state's `PositionFixes` as the mocap stream
  (`MOCAP_STREAM`): ``--position auto`` then picks mocap and the estimator
  fuses it exactly as over MAVLink (`offboard.flight.source_choice`).

Only ODOMETRY of estimator type MOCAP from the first system heard is taken;
the rest is refused and counted (``not_mocap:NAME``, ``wrong_sysid:NAME``,
``non_finite:ODOMETRY``, ``out_of_range:ODOMETRY``, ``old_fix:ODOMETRY``,
``time_jump:ODOMETRY``), never forwarded. The stamp (``time_usec``) must be
on the vehicle's clock (s since its boot: the emulator's are); a fix is
used once that clock is heard and only within ``MAX_STAMP_JUMP_S`` of it.
Frames: MAVLink NED in, world (z up) out; vehicle seconds.

The reader thread starts on the first `receive` (a swarm forks its runners
before any flight), and `close` stops it before the link closes.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Sequence

import numpy as np

from offboard.flight.link.vehicle_link import OWN_COMPID, OWN_SYSID
from offboard.flight.link.vehicle_state import (
    MAX_POSITION_M,
    MAX_STAMP_JUMP_S,
    VehicleState,
)
from offboard.flight.position_source import MOCAP_STREAM, PositionFix
from protocol.codec import Codec, Received
from protocol.enums import EstimatorType
from protocol.errors import ProtocolError
from protocol.frames import world_from_ned
from protocol.link import UdpLink, parse_udp_url
from protocol.messages import Odometry

READ_TIMEOUT_S = 0.05
"""Wall s the reader waits per look (how soon `close` stops it)."""
MAX_QUEUED = 1024
"""Fixes and refusals queued for the tick thread at most (a flood cannot grow)."""

Forward = Callable[[Sequence[float]], bool]
"""Sends a world position (m) to the vehicle; False when it was not sent."""


class MocapInput:
    """Motion-capture ODOMETRY from ``url`` into ``state``, forwarded by ``forward``.

    Args:
        url: ``udpin:HOST:PORT`` (or ``udpout:``) where the mocap arrives.
        state: the vehicle's state (its clock, position fixes, rejections).
        forward: sends each accepted fix to the vehicle, or None.

    Raises:
        ProtocolError: a bad URL, or the port cannot be bound.
    """

    def __init__(self, url: str, state: VehicleState, forward: Forward | None = None):
        self.url = url
        self.link = UdpLink(url, Codec(OWN_SYSID, OWN_COMPID))
        self.state = state
        self._forward = forward
        self._queue: queue.Queue[tuple] = queue.Queue(MAX_QUEUED)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._system: int | None = None
        self._last_t: float | None = None
        self.received = 0
        """Mocap fixes accepted by the reader."""
        self.forwarded = 0
        """Of them, sent to the vehicle (as external position)."""
        self.fused = 0
        """Fixes handed to the position fixes (on the vehicle's clock)."""

    # ---- the reader thread --------------------------------------------------

    def start(self) -> None:
        """Start the reader thread (idempotent)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._read, name="mocap-input",
                                            daemon=True)  # fmt: skip
            self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                received = self.link.recv(READ_TIMEOUT_S)
            except ProtocolError:  # closed under us
                return
            for rx in received:
                self._take(rx)

    def _take(self, rx: Received) -> None:
        """Check one frame; forward and queue a fix, or queue the refusal."""
        refusal = self._refusal(rx)
        if refusal is not None:
            self._put(("refused", *refusal))
            return
        msg: Odometry = rx.message  # type: ignore[assignment]
        t = self._last_t = msg.time_usec * 1e-6
        pos_world = world_from_ned(np.array(msg.pos_ned, dtype=float))
        self.received += 1
        if self._forward is not None and self._forward(pos_world):
            self.forwarded += 1
        self._put(("fix", t, pos_world))

    def _refusal(self, rx: Received) -> tuple[str, str] | None:
        """Why ``rx`` is not a mocap fix to believe (reason, detail), or None."""
        msg = rx.message
        name = getattr(msg, "mavlink_name", type(msg).__name__)
        if not isinstance(msg, Odometry) or msg.estimator_type != EstimatorType.MOCAP:
            return f"not_mocap:{name}", "not ODOMETRY of estimator type MOCAP"
        if self._system is None:
            self._system = rx.src_system
        if rx.src_system != self._system:
            return f"wrong_sysid:{name}", f"system {rx.src_system}"
        t, pos = msg.time_usec * 1e-6, np.array(msg.pos_ned, dtype=float)
        if not np.isfinite(pos).all():
            return f"non_finite:{name}", f"pos {pos.tolist()}"
        if np.abs(pos).max() > MAX_POSITION_M:
            return f"out_of_range:{name}", f"pos {pos.tolist()}"
        if self._last_t is not None and t <= self._last_t:
            return f"old_fix:{name}", f"stamp {t:.6f} s after {self._last_t:.6f} s"
        return None

    def _put(self, item: tuple) -> None:
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            pass  # the tick thread is behind: the oldest matter, these are dropped

    # ---- the tick thread ----------------------------------------------------

    def receive(self) -> None:
        """Offer the fixes that arrived to the position fixes (a session receiver)."""
        self.start()
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item[0] == "refused":
                self.state.rejections.reject(item[1], item[2])
            else:
                self._fuse(*item[1:])

    def _fuse(self, t: float, pos_world: np.ndarray) -> None:
        clock = self.state.clock
        if not clock.synced:
            return  # no vehicle clock yet to put it on
        received = clock.now()
        if abs(t - received) > MAX_STAMP_JUMP_S:
            why = f"stamp {t:.3f} s, vehicle clock {received:.3f} s"
            self.state.rejections.reject("time_jump:ODOMETRY", why)
            return
        if self.state.positions.offer(
            PositionFix(t, pos_world, MOCAP_STREAM, received)
        ):
            self.fused += 1

    def describe(self) -> str:
        """One line: what came in and what was forwarded."""
        return (
            f"mocap {self.url}: {self.received} fixes, {self.fused} fused, "
            f"{self.forwarded} sent to the vehicle as external position"
        )

    def close(self) -> None:
        """Stop the reader thread, then close the socket (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.link.close()


def check_mocap_url(url: str) -> None:
    """``--mocap``: a MAVLink UDP URL.

    Raises:
        ProtocolError: naming the flag, the value and the forms.
    """
    try:
        parse_udp_url(url)
    except ProtocolError as exc:
        raise ProtocolError(f"--mocap {url!r}: {exc}") from None
