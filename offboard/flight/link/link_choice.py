"""The one place the ``--connect`` URL picks the link: MAVLink or CRTP.

- ``udpin:HOST:PORT`` / ``udpout:HOST:PORT``: MAVLink
  (`offboard.flight.link.vehicle_link`, ``protocol.link``'s strict form);
- ``udp://HOST:PORT``: CRTP over cflib's UDP driver (a simulator: this
  project's ``sitl --crtp``, CrazySim), one packet per datagram;
- ``radio://DEV/CHANNEL/RATE[/ADDRESS]``: CRTP over a Crazyradio (DEV a
  dongle index, CHANNEL 0 ... 125, RATE ``250K`` / ``1M`` / ``2M``,
  ADDRESS up to 10 hex digits): the same code path through cflib.

`link_kind` tells which (a bad URL is a `ProtocolError` naming the forms);
`open_vehicle_link` makes the `Link` (no I/O for CRTP until its connect
phase: a swarm forks its runners first) and `phases_for` its
`VehiclePhases`. What CRTP cannot do is refused here, before anything is
sent: ``--vehicle px4`` (PX4 parameters are MAVLink), ``--position mocap``
without ``--mocap`` (the motion capture's own socket, `open_mocap_input`:
its fixes fused and forwarded to the vehicle as external position), signing;
over MAVLink ``--mocap`` (the mocap comes on the vehicle's link).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from offboard.flight.config import FlyConfig
from offboard.flight.link import Link, LinkKind, VehiclePhases
from offboard.flight.link.crtp_link import CrtpLink
from offboard.flight.link.crtp_phases import CrtpPhases
from offboard.flight.link.mavlink_phases import MavlinkPhases
from offboard.flight.link.mocap_input import MocapInput, check_mocap_url
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_link import VehicleLink
from offboard.flight.position_source import PositionFixes, PositionSource
from offboard.flight.session import Session
from offboard.vehicle.px4 import PX4
from protocol.errors import ProtocolError
from protocol.link import parse_udp_url

_UDP = re.compile(r"udp://([^:/\s?#]+):(\d{1,5})")
_RADIO = re.compile(
    r"radio://(\d{1,2})/(\d{1,3})/(250K|1M|2M)(?:/([0-9A-Fa-f]{1,10}))?(\?[\w=&]*)?"
)
FORMS = (
    "udpin:HOST:PORT or udpout:HOST:PORT (MAVLink), udp://HOST:PORT or "
    "radio://DEV/CHANNEL/RATE[/ADDRESS] (CRTP through cflib, e.g. "
    "udp://127.0.0.1:19850, radio://0/80/2M/E7E7E7E7E7)"
)
"""Every URL form ``--connect`` takes, for the messages."""


@dataclass(frozen=True)
class CrtpUri:
    """A checked cflib URI.

    Attributes:
        uri: as given (cflib parses it again).
        host, port: a ``udp://`` URI's; None for a radio.
    """

    uri: str
    host: str | None = None
    port: int | None = None

    @property
    def is_udp(self) -> bool:
        """``udp://HOST:PORT``."""
        return self.port is not None


def parse_crtp_uri(url: str) -> CrtpUri:
    """Check a CRTP URI strictly.

    Raises:
        ProtocolError: not ``udp://HOST:PORT`` (port 1 ... 65535) or
            ``radio://DEV/CHANNEL/RATE[/ADDRESS]`` (channel 0 ... 125).
    """
    udp = _UDP.fullmatch(url)
    if udp is not None:
        port = int(udp.group(2))
        if not 1 <= port <= 65_535:
            raise ProtocolError(f"link URL {url!r}: port {port}: expected 1..65535")
        return CrtpUri(url, udp.group(1), port)
    radio = _RADIO.fullmatch(url)
    if radio is not None:
        if int(radio.group(2)) > 125:
            raise ProtocolError(
                f"link URL {url!r}: channel {radio.group(2)}: expected 0..125"
            )
        return CrtpUri(url)
    raise ProtocolError(f"link URL {url!r}: expected {FORMS}")


def link_kind(url: str) -> LinkKind:
    """Which protocol ``url`` speaks (checked).

    Raises:
        ProtocolError: neither form, naming every form.
    """
    if isinstance(url, str) and url.startswith(("udp://", "radio://")):
        parse_crtp_uri(url)
        return LinkKind.CRTP
    try:
        parse_udp_url(url)
    except ProtocolError as exc:
        raise ProtocolError(f"{exc}; or CRTP: {FORMS}") from None
    return LinkKind.MAVLINK


def count_up(url: str, k: int) -> str:
    """``url`` with its port counted up by ``k`` (vehicle k + 1 of a swarm).

    Raises:
        ProtocolError: a bad URL, or a radio URI (a vehicle each: give one
            URI per vehicle).
    """
    if link_kind(url) is LinkKind.MAVLINK:
        u = parse_udp_url(url)
        return f"{u.mode}:{u.host}:{u.port + k}"
    crtp = parse_crtp_uri(url)
    if not crtp.is_udp:
        raise ProtocolError(
            f"link URL {url!r}: a radio URI names one Crazyflie: give one "
            "--connect URI per vehicle"
        )
    return f"udp://{crtp.host}:{crtp.port + k}"  # type: ignore[operator]


def check_crtp_config(config: FlyConfig) -> None:
    """Refuse what a flight over CRTP cannot do (before anything is sent).

    Raises:
        ValueError: ``--vehicle px4``, ``--position mocap`` without
            ``--mocap``, or a signing key.
    """
    if (config.vehicle or config.profile) == PX4:
        raise ValueError(
            f"--vehicle px4 over CRTP ({config.connect}): PX4's parameters are "
            "read over MAVLink; fly a Crazyflie's vehicle file (--vehicle NAME|FILE)"
        )
    if config.position is PositionSource.MOCAP and config.mocap is None:
        raise ValueError(
            f"--position mocap over CRTP ({config.connect}): expected --mocap "
            "udpin:HOST:PORT, where the lab's motion-capture ODOMETRY arrives "
            "(docs/vehicles.md); or fly on the Crazyflie's own estimate "
            "(--position vehicle or auto)"
        )
    if config.signing_key is not None:
        raise ValueError("--signing-key is MAVLink 2 signing: CRTP has none")


def open_vehicle_link(
    config: FlyConfig, rejections: Rejections, positions: PositionFixes
) -> Link:
    """The link ``config.connect`` names (a MAVLink socket is bound now).

    Raises:
        ProtocolError: a bad URL; OSError: a socket or log file that cannot
            be opened; ValueError: `check_crtp_config`.
    """
    if link_kind(config.connect) is LinkKind.CRTP:
        check_crtp_config(config)
        if config.mocap is not None:
            check_mocap_url(config.mocap)
        return CrtpLink(config.connect, rejections, config.tlog, positions)
    if config.mocap is not None:
        raise ValueError(
            f"--mocap {config.mocap} over MAVLink ({config.connect}): the motion "
            "capture comes on the vehicle's link (ODOMETRY of estimator type "
            "MOCAP); --mocap is for a Crazyflie over CRTP"
        )
    return VehicleLink(config.connect, config.sysid, rejections,
                       config.signing_key, config.tlog, positions)  # fmt: skip


def open_mocap_input(config: FlyConfig, link: Link) -> MocapInput | None:
    """``--mocap``: its socket bound, forwarding to ``link`` (None without it).

    Raises:
        ProtocolError: the port cannot be bound (``link`` is closed first).
    """
    if config.mocap is None or not isinstance(link, CrtpLink):
        return None
    try:
        return MocapInput(config.mocap, link.state, link.extpos)
    except ProtocolError:
        link.close()
        raise


def phases_for(
    link: Link, session: Session, progress: Callable[[str], None]
) -> VehiclePhases:
    """The vehicle actions of ``link``'s protocol."""
    if isinstance(link, CrtpLink):
        return CrtpPhases(session, link, progress)
    assert isinstance(link, VehicleLink)
    return MavlinkPhases(session, link, progress)
