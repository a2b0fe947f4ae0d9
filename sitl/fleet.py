"""Several emulated vehicles in one room, on one vehicle clock.

`Fleet` runs M vehicles (system ids 1..M unless given), each a `Vehicle`
with its own profile and start position, its own `VehicleServer` (PX4
behaviour) and its own `Mocap`. One loop advances all of them together
on one `VehicleClock`, so their timestamps agree, and checks physical
contact after every physics pass (`sitl.physics.contact`).

Links, two layouts:

- **a port each** (the default): vehicle k has its own UDP link, as PX4's
  multi-vehicle SITL does (instance k on port 14540 + k); a guidance
  process per vehicle listens on its own port;
- **one link** (``one_link=True``): every vehicle's traffic goes through
  one UDP socket, each vehicle framing with its own system id, and every
  message received is offered to every vehicle's server, which acts only
  on messages addressed to it (``target_system`` 0 or its id), as PX4 and
  MAVLink routing do. This is what a MAVLink router (MAVProxy) sees on
  its master link.

CRTP (``crtp``, `sitl.crtp`): vehicle k (0-based) gets its own CRTP port,
``crtp``'s port + k, as CrazySim numbers its drones (19850 + k). A vehicle
whose link is ``none`` speaks CRTP only, as a lone ``sitl --link none``
does: no MAVLink socket, no PX4 state machine or control tick, its motors
enabled at boot (a Crazyflie 2 auto-arms) and owned by its CRTP port.

Realism (`sitl.physics.realism`): every vehicle has the effects of
``realism``, as a lone ``sitl`` with the same flags, each with its own
noise (vehicle k's generator is seeded ``seed + k``, so its IMU noise and
bias, mocap and estimate noise are its own), its own cell (``battery_soc``
at boot) and, with ``latency``, its profile's lab latencies on its mocap and
on its link (one link: the first vehicle's). Wind and gusts
(`sitl.physics.wind`) blow on every vehicle alike, each through its own
velocity.

Contact: when two vehicles' centres come closer than ``contact_radius_m``
both crash: the state machine is disarmed by force and the vehicle latches
``crashed`` (motors cut, the vehicle falls; arming is refused from then on),
each sends a STATUSTEXT (severity CRITICAL, ``collision with vehicle N at
D m: motors cut``) and the emulator logs a line to stderr.
"""

from __future__ import annotations

import select
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from protocol.codec import Codec
from protocol.enums import MavComponent, MavSeverity
from protocol.link import UdpLink
from protocol.messages import StatusText
from protocol.signing import SigningConfig, load_signing_key
from sitl.clock import VehicleClock
from sitl.crtp.endpoint import CrtpEndpoint
from sitl.crtp.no_mavlink import NONE_URL, NoMavlinkLink
from sitl.crtp.transport import offset_url
from sitl.link.impaired_link import ImpairedLink
from sitl.link.impairment import ImpairmentConfig
from sitl.physics.contact import DEFAULT_RADIUS_M, Contact, ContactMonitor
from sitl.physics.estimate import EstimateConfig, StateEstimate
from sitl.physics.mocap import Mocap, MocapConfig
from sitl.physics.realism import Realism
from sitl.physics.wind import WindModel
from sitl.profile import load_profile
from sitl.px4.server import Outgoing, ServerConfig, VehicleServer
from sitl.runner import MAX_TICKS_PER_PASS, lab_latencies
from sitl.vehicle import Vehicle


@dataclass(frozen=True)
class FleetVehicle:
    """One vehicle of the fleet: its id, profile, start (world, m) and link URL."""

    system_id: int
    start_world: tuple[float, float, float]
    link: str
    profile: str = "cf21"


@dataclass(frozen=True)
class FleetConfig:
    """Everything one fleet emulator process needs."""

    vehicles: tuple[FleetVehicle, ...]
    speed: float = 1.0
    one_link: bool = False
    """All vehicles on the first vehicle's link (see the module docstring)."""
    contact_radius_m: float = DEFAULT_RADIUS_M
    mocap: MocapConfig = field(default_factory=MocapConfig)
    estimate: EstimateConfig = field(default_factory=EstimateConfig)
    """Every vehicle's own estimate (`sitl.physics.estimate`)."""
    crtp: str | None = None
    """``udp:HOST:PORT``: CRTP too, vehicle k (0-based) on PORT + k."""
    signing_key: Path | None = None
    duration_s: float = float("inf")
    seed: int | None = None
    realism: Realism = field(default_factory=Realism)
    """Every vehicle's realism effects (`sitl.physics.realism`); none: ideal."""
    battery_soc: float | None = None
    """Every cell's charge at boot, 0 ... 1 (None: the profiles'; ``battery``)."""
    wind: WindModel = field(default_factory=WindModel)
    """The room's wind and gusts, the same for every vehicle (`sitl.physics.wind`)."""

    def __post_init__(self) -> None:
        ids = [v.system_id for v in self.vehicles]
        if not ids:
            raise ValueError("fleet vehicles = (): expected at least one vehicle")
        if len(set(ids)) != len(ids) or not all(1 <= i <= 255 for i in ids):
            raise ValueError(f"fleet system ids = {ids}: expected distinct 1..255")
        links = [v.link for v in self.vehicles]
        if NONE_URL in links and self.one_link:
            raise ValueError("fleet link none: not with one_link (no link to share)")
        mavlink = [link for link in links if link != NONE_URL]
        if not self.one_link and len(set(mavlink)) != len(mavlink):
            raise ValueError(f"fleet links = {links}: expected one link per vehicle")


class _Member:
    """One vehicle with its server, mocap, codecs and link."""

    def __init__(
        self,
        spec: FleetVehicle,
        link: UdpLink | NoMavlinkLink | None,
        signing: SigningConfig | None,
        config: FleetConfig,
        index: int,
    ):
        seed = None if config.seed is None else config.seed + index
        self.spec = spec
        profile = load_profile(spec.profile)
        mocap, lab_link = lab_latencies(
            config.realism, profile, config.mocap, ImpairmentConfig()
        )
        self.vehicle = v = Vehicle(profile, spec.start_world, seed=seed,
                                   realism=config.realism,
                                   battery_soc=config.battery_soc)  # fmt: skip
        self.estimate = StateEstimate(config.estimate, seed=seed)
        self.estimate.observe(v.t, v.position_world, v.velocity_world)
        self.server = VehicleServer(
            self.vehicle, ServerConfig(system_id=spec.system_id), self.estimate
        )
        self.mocap = Mocap(mocap, seed=seed)
        ids = self.server.config
        self.codec = Codec(ids.system_id, ids.component_id, signing)
        self.mocap_codec = Codec(ids.system_id, ids.mocap_component_id, signing)
        self.speaks_mavlink = spec.link != NONE_URL
        if not self.speaks_mavlink:
            link = NoMavlinkLink()
            v.set_motors_enabled(True)  # no PX4 layer: a CF2 auto-arms
        self.link = link or open_link(spec.link, self.codec, lab_link,
                                      lambda: v.t, seed)  # fmt: skip
        self.crtp = None
        if config.crtp is not None:
            url = offset_url(config.crtp, index)
            self.crtp = CrtpEndpoint(url, v, self.estimate.at,
                                     owns_motors=not self.speaks_mavlink,
                                     fuse=self.estimate.fuse_external)  # fmt: skip

    def send(self, out: list[Outgoing]) -> None:
        for o in out:
            self.link.send(
                o.message, via=self.mocap_codec if o.from_mocap else self.codec
            )


def open_link(
    url: str,
    codec: Codec,
    impairment: ImpairmentConfig,
    now: Callable[[], float],
    seed: int | None,
) -> UdpLink:
    """A vehicle's UDP link; delayed as ``impairment`` says if it is active."""
    if not impairment.active:
        return UdpLink(url, codec)
    return ImpairedLink(url, codec, None, impairment, now, seed)


def _log(t: float, text: str) -> None:
    print(f"sitl t={t:9.3f} {text}", file=sys.stderr, flush=True)


class Fleet:
    """M emulated vehicles on one clock, a link each or one link for all."""

    def __init__(self, config: FleetConfig):
        if config.crtp is None and any(v.link == NONE_URL for v in config.vehicles):
            raise ValueError("fleet link none: expected crtp (the vehicle must speak)")
        self.config = config
        signing = None
        if config.signing_key is not None:
            signing = SigningConfig(key=load_signing_key(config.signing_key))
        shared = None
        if config.one_link:
            first = config.vehicles[0]
            codec = Codec(first.system_id, MavComponent.AUTOPILOT, signing)
            _, lab_link = lab_latencies(config.realism, load_profile(first.profile),
                                        MocapConfig(), ImpairmentConfig())  # fmt: skip
            shared = open_link(first.link, codec, lab_link, lambda: self.t,
                               config.seed)  # fmt: skip
        self.members = [
            _Member(spec, shared, signing, config, k)
            for k, spec in enumerate(config.vehicles)
        ]
        self.links = list(
            {id(m.link): m.link for m in self.members if m.speaks_mavlink}.values()
        )
        self.contacts = ContactMonitor(
            [m.spec.system_id for m in self.members], config.contact_radius_m
        )
        self.clock = VehicleClock(config.speed)

    @property
    def t(self) -> float:
        """Vehicle time, s (all vehicles share it)."""
        return self.members[0].vehicle.t

    # ---- I/O ----------------------------------------------------------------

    def poll(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` on every link; hand each message to its vehicles."""
        crtp = [m.crtp for m in self.members if m.crtp is not None]
        if timeout_s > 0:
            select.select([*self.links, *crtp], [], [], timeout_s)
        now = self.t
        for link in self.links:
            for rx in link.recv(0.0):
                for m in self.members:
                    if m.link is link:
                        m.send(m.server.handle(rx, now))
        for endpoint in crtp:
            endpoint.poll(now)

    # ---- physics --------------------------------------------------------------

    def advance(self, until: float) -> None:
        """Step every vehicle to ``until`` (s), stopping at every vehicle's events."""
        members = self.members
        dt = Vehicle.DT
        while self.t + 5e-4 < until:
            stop = until
            for m in members:
                stop = min(stop, m.mocap.next_sample_t)
                if m.speaks_mavlink:
                    stop = min(stop, m.server.next_event())
                if m.crtp is not None:
                    stop = min(stop, m.crtp.next_event())
            ticks = max(1, min(MAX_TICKS_PER_PASS, round((stop - self.t) / dt)))
            wind, now = self.config.wind, self.t
            for m in members:
                v = m.vehicle
                v.step(ticks, wind.force_world(now, v.velocity_world))
            now = self.t
            for m in members:
                self._events(m, now)
            self._check_contact(now)

    def _events(self, m: _Member, now: float) -> None:
        v, server, mocap = m.vehicle, m.server, m.mocap
        m.estimate.observe(now, v.position_world, v.velocity_world)
        mocap.observe(now, v.position_world)
        for sample in mocap.poll(now):
            m.send([server.mocap_message(sample.t_sample, sample.position_world)])
        if m.crtp is not None:
            m.crtp.push(now)
        if not m.speaks_mavlink:
            return
        if server.control_due(now):
            server.control(now)
            for event in server.take_events():
                _log(now, f"vehicle {m.spec.system_id}: {event}")
        m.send(server.telemetry_due(now))

    def _check_contact(self, now: float) -> None:
        positions = [m.vehicle.position_world for m in self.members]
        for contact in self.contacts.check(now, positions):
            self._crash(contact, now)

    def _crash(self, contact: Contact, now: float) -> None:
        """Both vehicles of ``contact`` crash: disarmed by force, motors cut."""
        a, b = contact.system_ids
        d = contact.distance_m
        _log(now, f"contact: vehicles {a} and {b} at {d:.3f} m: both crashed")
        by_id = {m.spec.system_id: m for m in self.members}
        for me, other in ((a, b), (b, a)):
            m = by_id[me]
            m.server.sm.request_disarm(now, landed=False, force=True)
            m.vehicle.crash()
            text = f"collision with vehicle {other} at {d:.2f} m: motors cut"
            m.send([Outgoing(StatusText(severity=MavSeverity.CRITICAL, text=text))])
            for event in m.server.take_events():
                _log(now, f"vehicle {me}: {event}")

    # ---- the loop -----------------------------------------------------------

    def run(self, stop: threading.Event | None = None) -> None:
        """Run until ``stop`` is set or ``duration_s`` of vehicle time has passed."""
        c = self.config
        for m in self.members:
            where = c.vehicles[0].link if c.one_link else m.spec.link
            _log(0.0, f"vehicle {m.spec.system_id}: {m.vehicle.profile.name} at "
                      f"{m.spec.start_world} on {where}")  # fmt: skip
        _log(0.0, f"{len(self.members)} vehicles at {c.speed:g}x, "
                  f"contact radius {c.contact_radius_m:g} m, "
                  f"{c.realism.label}")  # fmt: skip
        step = MAX_TICKS_PER_PASS * Vehicle.DT
        try:
            while not (stop and stop.is_set()) and self.t < c.duration_s:
                due = min(self.clock.due(), c.duration_s)
                if due - self.t < Vehicle.DT:
                    wait = self.clock.wall_until(self.t + Vehicle.DT)
                    self.poll(min(wait, 0.05))
                    continue
                self.poll(0.0)
                self.advance(min(due, self.t + step))
        finally:
            self.close()

    def close(self) -> None:
        """Close every socket (idempotent)."""
        for link in self.links:
            link.close()
        for m in self.members:
            if m.crtp is not None:
                m.crtp.close()
