"""A Crazyflie over CRTP through real cflib: the `Link` of ``udp://`` and ``radio://``.

`CrtpLink` holds one ``cflib.crazyflie.Crazyflie``. cflib runs its own
threads (the driver's receive thread, the incoming-packet handler, the
parameter updater, the 10 Hz latency ping) and calls back on them; every
callback here only puts a tuple on a thread-safe queue (or a deque), never
sleeps, never touches the vehicle's state. `receive` (the tick thread)
takes them into the `VehicleState` (`offboard.flight.link.crtp_telemetry`),
the connection's progress and the packet log.

- **Connect** (`open`, then the phases wait, `offboard.flight.link.crtp_phases`):
  ``cf.open_link(uri)`` returns at once; cflib's ``connected`` (TOCs read)
  and ``fully_connected`` (every parameter read) follow, or
  ``connection_failed`` (nothing listens: ECONNREFUSED at once; no
  Crazyradio). cflib has no deadline of its own over UDP: a vehicle that
  never answers is the phases' ``no_vehicle``.
- **Logs** (`start_logs`): the two 100 Hz ``LogConfig`` objects of
  `offboard.flight.link.crtp_telemetry.LOG_BLOCKS`; a variable missing from the
  vehicle's TOC is a ValueError naming it.
- **Setpoints** (`send_setpoint`): ``cf.commander.send_setpoint`` with
  `offboard.flight.link.legacy_setpoint.cflib_setpoint` of the guidance setpoint
  at the vehicle's yaw; one that cannot be converted (not finite) is not
  sent and is counted (``non_finite:setpoint``).
- **Stray setup answers**: cflib continues its connect sequence (the log
  and parameter TOCs: a log reset on the vehicle, which deletes the
  runner's blocks) whenever a link-source or protocol-version answer
  arrives (``PlatformService._callback``, cflib 0.1.34), asked for or not.
  Once ``connected``, that continuation is replaced: a stray answer (a
  corrupted or forged packet) is counted as ``unsolicited:platform`` and
  changes nothing.
- **Link loss**: cflib's ``connection_lost`` (the vehicle's socket gone:
  about 0.2 s after a kill, from the ICMP error) is `link_lost`; a vehicle
  alive but silent is the session's telemetry timeout.
- **Packet log** (``packet_log``): cflib's ``packet_received`` and
  ``packet_sent`` callers, timestamped there, written by the tick thread
  in the CRTP packet log format (`protocol.crtp.packet_log`), flushed at
  least every 0.25 s.
- **External position** (``extpos``, `offboard.flight.link.extpos_forward`):
  the mocap fixes of ``--mocap`` sent to the vehicle (port 6), in the
  packet log like every other packet.
- **Close** (`close`): ``cf.close_link()``, which sends one zero setpoint
  (motors off) while the link is up, and stops cflib's threads; then the
  packet log is written out and closed.

cflib's own logging (tracebacks of driver errors included) goes nowhere,
and its records are not even made: what matters reaches the runner as a
callback, said in one line. (Each malformed packet makes cflib log a
traceback from its receive thread; a handler formats it there, under the
GIL the tick loop shares, and pytest 9.2 attaches its capture handler to
non-propagating loggers too.)
"""

from __future__ import annotations

import logging
import queue
import time
from collections import deque
from pathlib import Path

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crtp.crtpstack import CRTPPacket

from offboard.flight.link import LinkKind
from offboard.flight.link.crtp_telemetry import LOG_BLOCKS, LOG_PERIOD_MS, CrtpTelemetry
from offboard.flight.link.extpos_forward import ExtposForward
from offboard.flight.link.legacy_setpoint import ZERO, CflibSetpoint, cflib_setpoint
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_state import VehicleState
from offboard.flight.position_source import PositionFixes
from offboard.guidance.step import Setpoint
from protocol.crtp.packet_log import RECEIVED, SENT, PacketLogWriter

MAX_EVENTS = 1024
"""Queued callbacks taken per `CrtpLink.receive` at most (a flood cannot stall)."""


def one_line(message: str) -> str:
    """The text of a cflib error up to its traceback, on one line."""
    head = str(message).split("\n\n", 1)[0]
    return ": ".join(line.strip() for line in head.splitlines() if line.strip())


def quiet_cflib() -> None:
    """No cflib log records at all (nor their tracebacks), on stderr or elsewhere."""
    log = logging.getLogger("cflib")
    if not any(isinstance(h, logging.NullHandler) for h in log.handlers):
        log.addHandler(logging.NullHandler())
    log.propagate = False
    log.setLevel(logging.CRITICAL + 1)  # children at NOTSET inherit: nothing enabled


def init_drivers() -> None:
    """Initialise the cflib link drivers, once per process (udp, radio, usb, ...)."""
    if not cflib.crtp.CLASSES:
        cflib.crtp.init_drivers()


class CrtpLink:
    """One Crazyflie over one cflib link (see the module docstring).

    Args:
        uri: a cflib URI (``udp://HOST:PORT``, ``radio://...``), checked by
            `offboard.flight.link.link_choice`.
        rejections: where refused input is counted.
        packet_log: write every packet both ways here, or None.
        positions: the position streams and the choice among them.

    Raises:
        ProtocolError: the packet log cannot be created.
    """

    kind = LinkKind.CRTP

    def __init__(
        self,
        uri: str,
        rejections: Rejections,
        packet_log: Path | None = None,
        positions: PositionFixes | None = None,
    ):
        self.uri = uri
        self.rejections = rejections
        self.state = VehicleState(None, rejections, positions)
        self.telemetry = CrtpTelemetry(self.state)
        self._packet_log = packet_log
        self._writer = PacketLogWriter(packet_log) if packet_log else None
        self._events: queue.SimpleQueue[tuple] = queue.SimpleQueue()
        self._packets: deque[tuple[int, int, bytes]] = deque()
        self.cf = Crazyflie()
        self.extpos = ExtposForward(self.cf)
        """Positions to the vehicle as external position (``--mocap``)."""
        self.log_configs = {name: self._log_config(name) for name in LOG_BLOCKS}
        self._subscribe()
        self.opened_wall: float | None = None
        self.connected_s: float | None = None
        """Wall s from `open` to cflib's ``connected`` (the TOCs read)."""
        self.params_s: float | None = None
        """Wall s from `open` to ``fully_connected`` (every parameter read)."""
        self.failure: str | None = None
        """Why the connection failed (cflib's ``connection_failed``, a log error)."""
        self.lost: str | None = None
        """Why the link was lost (cflib's ``connection_lost``)."""
        self.setpoints_sent = 0
        self._closed = False

    @property
    def packet_log(self) -> Path | None:
        """The CRTP packet log, or None."""
        return self._packet_log

    @property
    def fully_connected(self) -> bool:
        """Whether cflib has read the TOCs and every parameter."""
        return self.params_s is not None

    def _log_config(self, name: str) -> LogConfig:
        lc = LogConfig(name, period_in_ms=LOG_PERIOD_MS)
        for variable in LOG_BLOCKS[name]:
            lc.add_variable(variable, "float")
        lc.data_received_cb.add_callback(self._on_log)
        lc.error_cb.add_callback(self._on_log_error)
        return lc

    def _subscribe(self) -> None:
        cf, put = self.cf, self._events.put
        cf.connected.add_callback(self._on_connected)
        cf.fully_connected.add_callback(lambda uri: put(("params", time.monotonic())))
        cf.connection_failed.add_callback(lambda uri, msg: put(("failed", msg)))
        cf.connection_lost.add_callback(lambda uri, msg: put(("lost", msg)))
        cf.packet_received.add_callback(lambda pk: self._on_packet(RECEIVED, pk))
        cf.packet_sent.add_callback(lambda pk: self._on_packet(SENT, pk))

    # ---- cflib's threads: hand over, nothing else --------------------------

    def _on_connected(self, uri: str) -> None:
        """The connect sequence is done: a stray platform answer may not restart it."""
        self.cf.platform._callback = self._on_stray_setup  # noqa: SLF001
        self._events.put(("connected", time.monotonic()))

    def _on_stray_setup(self) -> None:
        self._events.put(("stray_setup",))

    def _on_log(self, ts: int, data: dict, lc: LogConfig) -> None:
        self._events.put(("log", lc.name, ts, data))

    def _on_log_error(self, lc: LogConfig, message: str) -> None:
        self._events.put(("log_error", lc.name, message))

    def _on_packet(self, direction: int, pk: CRTPPacket) -> None:
        if self._writer is not None:
            data = bytes([pk.header & 0xFF]) + bytes(pk.data)
            self._packets.append((time.time_ns() // 1000, direction, data))

    # ---- the tick thread ----------------------------------------------------

    def open(self) -> None:
        """Start cflib's connect; it completes (or fails) in callbacks."""
        quiet_cflib()
        init_drivers()
        self.opened_wall = time.monotonic()
        self.cf.open_link(self.uri)

    def start_logs(self) -> None:
        """Add and start both log blocks (after cflib's ``connected``).

        Raises:
            ValueError: a variable is not in the vehicle's log TOC, or the
                block is refused by cflib.
        """
        for lc in self.log_configs.values():
            try:
                self.cf.log.add_config(lc)
            except (KeyError, AttributeError) as exc:
                raise ValueError(f"log block {lc.name}: {one_line(str(exc))}") from None
            lc.start()

    def receive(self, timeout_s: float) -> None:
        """Take what the callbacks handed over, waiting ``timeout_s`` for the first."""
        try:
            first = self._events.get(timeout=timeout_s) if timeout_s > 0 else None
        except queue.Empty:
            first = None
        if first is not None:
            self._handle(first)
        for _ in range(MAX_EVENTS):
            try:
                self._handle(self._events.get_nowait())
            except queue.Empty:
                break
        self._write_packets()

    def _handle(self, event: tuple) -> None:
        kind = event[0]
        if kind == "log":
            self.telemetry.accept(event[1], event[2], event[3])
        elif kind == "connected" and self.opened_wall is not None:
            self.connected_s = event[1] - self.opened_wall
        elif kind == "params" and self.opened_wall is not None:
            self.params_s = event[1] - self.opened_wall
        elif kind == "failed":
            self.failure = one_line(event[1])
        elif kind == "lost":
            self.lost = one_line(event[1])
        elif kind == "stray_setup":
            self.rejections.reject(
                "unsolicited:platform",
                "a link-source or protocol-version answer nobody asked for",
            )
        elif kind == "log_error":
            self.failure = f"log block {event[1]}: {one_line(event[2])}"

    def _write_packets(self) -> None:
        if self._writer is None:
            return
        while self._packets:
            self._writer.write(*self._packets.popleft())
        self._writer.flush_if_due()

    def send_setpoint(self, t: float, sp: Setpoint) -> None:
        """The legacy setpoint of ``sp`` at the vehicle's yaw.

        ``t`` is unused: a legacy setpoint carries no stamp.
        """
        try:
            out = cflib_setpoint(sp, self.state.yaw_world or 0.0)
        except ValueError as exc:
            self.rejections.reject("non_finite:setpoint", str(exc))
            return
        self.send(out)

    def send(self, sp: CflibSetpoint) -> None:
        """``cf.commander.send_setpoint`` (dropped by cflib once the link is down)."""
        self.cf.commander.send_setpoint(sp.roll_deg, sp.pitch_deg,
                                        sp.yaw_rate_deg_s, sp.thrust)  # fmt: skip
        self.setpoints_sent += 1

    def send_zero(self) -> None:
        """Level, zero thrust: releases the thrust lock; motors off."""
        self.send(ZERO)

    def heartbeat(self, t: float) -> None:
        """Nothing to send (cflib pings by itself); the packet log flushed if due."""
        if self._writer is not None:
            self._writer.flush_if_due()

    def round_trip_s(self) -> float | None:
        """None: the radio link's round trip is not measured (the lab's is assumed)."""
        return None

    def control_lost(self) -> str | None:
        """None: the legacy commander has no mode to leave."""
        return None

    def link_lost(self) -> str | None:
        """``CRTP link lost: ...`` once cflib said so, else None."""
        return f"CRTP link lost: {self.lost}" if self.lost else None

    def rejected(self) -> dict[str, dict[str, int]]:
        """Refused input: the log samples and setpoints refused here.

        cflib decodes CRTP itself: nothing is counted under ``decode``.
        """
        return {"decode": {}, "input": self.rejections.as_dict()}

    def close(self) -> None:
        """``close_link`` (one zero setpoint while up), then the packet log closed."""
        if self._closed:
            return
        self._closed = True
        self.extpos.close()
        if self.opened_wall is not None:
            self.cf.close_link()
        self._write_packets()
        if self._writer is not None:
            self._writer.close()
