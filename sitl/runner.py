"""The emulator's loop: vehicle ticks, MAVLink in and out, on the vehicle clock.

Each pass: drain the socket (answers go out at once), then advance the
vehicle in 1 ms ticks up to the next event (a telemetry message, the 100 Hz
control tick, a mocap sample) or to what the clock says is due, whichever
is first, then send what became due. When the vehicle is ahead of the
clock the loop waits on the socket, so a setpoint is handled as soon as it
arrives. Vehicle time runs ``speed`` times faster than wall time.

`Sitl.run` returns when asked to stop (SIGINT/SIGTERM in the CLI, a
``stop`` event in tests, or ``duration_s`` of vehicle time), and always
closes the socket and the tlog. Refused input is reported as
`sitl.px4.rejections` says (stderr and STATUSTEXT, a summary line at exit).

With ``crtp`` the vehicle also speaks CRTP on its own UDP port
(`sitl.crtp.endpoint`): the loop waits on both sockets, and stops stepping
for every log sample due. With ``link = "none"`` it speaks CRTP only: no
MAVLink socket, no PX4 state machine or control tick, and the motors
enabled at boot, as a Crazyflie auto-arms. The external positions a CRTP
client sends are fused into the vehicle's estimate
(`sitl.crtp.localization`). With ``mocap_out`` the motion capture goes
to a socket of its own (only its ODOMETRY, from the mocap component),
as a lab's mocap system streams to the offboard computer, not on the
vehicle's link: a CRTP-only vehicle in a mocap lab.
"""

from __future__ import annotations

import select
import sys
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path

from protocol.codec import Codec
from protocol.link import UdpLink
from protocol.signing import SigningConfig, load_signing_key
from protocol.tlog import TlogWriter
from sitl.clock import VehicleClock
from sitl.crtp.endpoint import CrtpEndpoint
from sitl.crtp.no_mavlink import NONE_URL, NoMavlinkLink
from sitl.crtp.server import REASONS as CRTP_REASONS
from sitl.link.impaired_link import ImpairedLink
from sitl.link.impairment import ImpairmentConfig
from sitl.physics.estimate import EstimateConfig, StateEstimate
from sitl.physics.mocap import Mocap, MocapConfig
from sitl.physics.realism import Realism
from sitl.physics.wind import WindModel
from sitl.profile import Profile, load_profile
from sitl.px4.rejections import REASONS, RejectionLog, summary
from sitl.px4.server import Outgoing, ServerConfig, VehicleServer
from sitl.vehicle import Vehicle

MAX_TICKS_PER_PASS = 20
"""Vehicle ms advanced between two looks at the socket."""


@dataclass(frozen=True)
class SitlConfig:
    """Everything one emulator process needs."""

    profile: str = "cf21"
    link: str = "udpout:127.0.0.1:14540"
    speed: float = 1.0
    mocap: MocapConfig = field(default_factory=MocapConfig)
    server: ServerConfig = field(default_factory=ServerConfig)
    start_world: tuple[float, float, float] = (0.0, 0.0, 0.0)
    signing_key: Path | None = None
    tlog: Path | None = None
    duration_s: float = float("inf")
    seed: int | None = None
    attitude_noise_rad: float = 0.0
    link_impairment: ImpairmentConfig = field(default_factory=ImpairmentConfig)
    """Loss, latency, ... of the emulator's own link, both ways (vehicle s)."""
    wind: WindModel = field(default_factory=WindModel)
    """Steady wind and gusts (`sitl.physics.wind`)."""
    estimate: EstimateConfig = field(default_factory=EstimateConfig)
    """The vehicle's own estimate's noise and latency (`sitl.physics.estimate`)."""
    crtp: str | None = None
    """``udp:HOST:PORT``: serve CRTP there too (`sitl.crtp`); None: MAVLink only."""
    realism: Realism = field(default_factory=Realism)
    """The realism effects on (`sitl.physics.realism`); all off: the ideal vehicle."""
    battery_soc: float | None = None
    """The cell's charge at boot, 0 ... 1 (None: the profile's; ``battery`` effect)."""
    mocap_out: str | None = None
    """``udpout:HOST:PORT``: the mocap ODOMETRY goes there, not on ``link``."""


def lab_latencies(
    realism: Realism, profile: Profile, mocap: MocapConfig, link: ImpairmentConfig
) -> tuple[MocapConfig, ImpairmentConfig]:
    """The mocap and link with the profile's lab latencies where they ask for none.

    The realism effect ``latency``: a motion-capture latency of 0 becomes the
    lab's, and so does a link latency of 0 (both ways); others are kept.
    Without the effect both come back as given.
    """
    if not realism.latency:
        return mocap, link
    lab = profile.realism.lab
    if mocap.latency_s == 0.0:
        mocap = replace(mocap, latency_s=lab.mocap_latency_s)
    if link.latency_s == 0.0:
        link = replace(link, latency_s=lab.link_latency_s)
    return mocap, link


def with_lab_latency(config: SitlConfig, profile: Profile) -> SitlConfig:
    """``config`` with the profile's lab latencies where it asks for none."""
    mocap, link = lab_latencies(
        config.realism, profile, config.mocap, config.link_impairment
    )
    return replace(config, mocap=mocap, link_impairment=link)


def _log(t: float, text: str) -> None:
    print(f"sitl t={t:9.3f} {text}", file=sys.stderr, flush=True)


class Sitl:
    """One emulated vehicle on one UDP link."""

    def __init__(self, config: SitlConfig):
        profile = load_profile(config.profile)
        self.config = config = with_lab_latency(config, profile)
        self.vehicle = Vehicle(
            profile,
            config.start_world,
            seed=config.seed,
            attitude_noise_rad=config.attitude_noise_rad,
            realism=config.realism,
            battery_soc=config.battery_soc,
        )
        v = self.vehicle
        self.estimate = StateEstimate(config.estimate, seed=config.seed)
        """The vehicle's own estimate: every protocol reports this one."""
        self.estimate.observe(v.t, v.position_world, v.velocity_world)
        self.server = VehicleServer(self.vehicle, config.server, self.estimate)
        self.mocap = Mocap(config.mocap, seed=config.seed)
        signing = None
        if config.signing_key is not None:
            signing = SigningConfig(key=load_signing_key(config.signing_key))
        ids = config.server
        self._codec = Codec(ids.system_id, ids.component_id, signing)
        self._mocap_codec = Codec(ids.system_id, ids.mocap_component_id, signing)
        self._tlog = TlogWriter(config.tlog) if config.tlog else None
        self.link = self._open_link()
        self.mocap_link = self._open_mocap_link()
        """The mocap's own socket (``mocap_out``), or None: on ``link``."""
        self.crtp = self._open_crtp()
        self.clock = VehicleClock(config.speed)
        self.rejections = RejectionLog(reasons=REASONS | CRTP_REASONS)
        self._closed = False

    def _open_link(self) -> UdpLink | NoMavlinkLink:
        c = self.config
        if c.link == NONE_URL:
            self.vehicle.set_motors_enabled(True)  # no PX4 layer: a CF2 auto-arms
            return NoMavlinkLink()
        if not c.link_impairment.active:
            return UdpLink(c.link, self._codec, self._tlog)
        return ImpairedLink(c.link, self._codec, self._tlog, c.link_impairment,
                            lambda: self.vehicle.t, c.seed)  # fmt: skip

    def _open_mocap_link(self) -> UdpLink | None:
        if self.config.mocap_out is None:
            return None
        try:
            return UdpLink(self.config.mocap_out, self._mocap_codec)
        except (ValueError, OSError):
            self.link.close()
            raise

    def _open_crtp(self) -> CrtpEndpoint | None:
        c = self.config
        if c.crtp is None:
            return None
        try:
            return CrtpEndpoint(c.crtp, self.vehicle, self.estimate.at,
                                owns_motors=c.link == NONE_URL,
                                fuse=self.estimate.fuse_external)  # fmt: skip
        except (ValueError, OSError):
            self.link.close()
            if self.mocap_link is not None:
                self.mocap_link.close()
            raise

    @property
    def speaks_mavlink(self) -> bool:
        """False with ``link = "none"`` (CRTP only)."""
        return self.config.link != NONE_URL

    def _send(self, out: list[Outgoing]) -> None:
        for o in out:
            self.link.send(o.message, via=self._mocap_codec if o.from_mocap else None)

    def receive(self, timeout_s: float) -> None:
        """Handle what arrives within ``timeout_s`` wall s; report new refusals."""
        now = self.vehicle.t
        crtp = self.crtp
        if crtp is not None and timeout_s > 0:  # wait on both sockets
            mavlink = [self.link] if self.speaks_mavlink else []
            select.select([*mavlink, crtp], [], [], timeout_s)
            timeout_s = 0.0
        for rx in self.link.recv(timeout_s):
            self._send(self.server.handle(rx, now))
        if crtp is not None:
            crtp.poll(now)
        crtp_rejected = [] if crtp is None else [crtp.rejected]
        for text in self.rejections.update(now, self._codec.rejected,
                                           self.server.rejected,
                                           *crtp_rejected):  # fmt: skip
            _log(now, text)
            self._send(self.server.status_text(now, text.split(":")[0], text))

    def advance(self, until: float) -> None:
        """Step the vehicle to ``until`` (s), stopping at every event."""
        v, server, mocap = self.vehicle, self.server, self.mocap
        wind = self.config.wind
        while v.t + 5e-4 < until:
            stop = min(until, mocap.next_sample_t)
            if self.speaks_mavlink:
                stop = min(stop, server.next_event())
            if self.crtp is not None:
                stop = min(stop, self.crtp.next_event())
            ticks = max(1, min(MAX_TICKS_PER_PASS, round((stop - v.t) / v.DT)))
            v.step(ticks, wind.force_world(v.t, v.velocity_world))
            now = v.t
            self.estimate.observe(now, v.position_world, v.velocity_world)
            mocap.observe(now, v.position_world)
            for sample in mocap.poll(now):
                out = server.mocap_message(sample.t_sample, sample.position_world)
                if self.mocap_link is not None:
                    self.mocap_link.send(out.message)
                else:
                    self._send([out])
            if self.crtp is not None:
                self.crtp.push(now)
            if not self.speaks_mavlink:
                continue
            if server.control_due(now):
                server.control(now)
                for event in server.take_events():
                    _log(now, event)
            self._send(server.telemetry_due(now))

    def run(self, stop: threading.Event | None = None) -> None:
        """Run until ``stop`` is set or ``duration_s`` of vehicle time has passed."""
        c = self.config
        crtp = f" and CRTP {c.crtp}" if c.crtp else ""
        _log(0.0, f"{self.vehicle.profile.name} on {c.link}{crtp}"
                  f" at {c.speed:g}x, {c.realism.label}")  # fmt: skip
        try:
            while (
                not (stop and stop.is_set()) and self.vehicle.t < self.config.duration_s
            ):
                due = min(self.clock.due(), self.config.duration_s)
                if due - self.vehicle.t < self.vehicle.DT:
                    wait = self.clock.wall_until(self.vehicle.t + self.vehicle.DT)
                    self.receive(min(wait, 0.05))
                    continue
                self.receive(0.0)
                self.advance(min(due, self.vehicle.t + MAX_TICKS_PER_PASS * 1e-3))
        finally:
            self.close()

    def rejection_report(self) -> str:
        """What came in and what was refused, by reason (the exit summary)."""
        s = self.link.stats()
        counts = self._codec.rejected + self.server.rejected
        return (
            f"received {s.datagrams_received} datagrams, {s.frames_received} frames;"
            f" rejected: {summary(counts)}"
        )

    def close(self) -> None:
        """Close the socket and flush the tlog (idempotent); log the rejections."""
        if not self._closed:
            self._closed = True
            _log(self.vehicle.t, self.rejection_report())
            if self.crtp is not None:
                _log(self.vehicle.t, self.crtp.report())
        self.link.close()
        if self.mocap_link is not None:
            self.mocap_link.close()
        if self.crtp is not None:
            self.crtp.close()
        if self._tlog is not None:
            self._tlog.close()
