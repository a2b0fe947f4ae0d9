"""The ``sitl`` command's fleet options: M vehicles in one process.

    sitl --vehicles M --start X1 Y1 Z1 ... XM YM ZM [--links URL1 ... URLM]
         [--one-link] [--profiles P1 ... PM] [--contact-radius R] ...

Vehicle k (1..M) gets system id k, the k-th start and the k-th link; without
``--links`` vehicle k sends to ``--link``'s port + k - 1 (PX4's
multi-vehicle convention). ``--one-link`` puts every vehicle on ``--link``
(one socket; messages are routed by target system id). ``--link none``
(with ``--crtp``): every vehicle speaks CRTP only, vehicle k on the CRTP
port + k - 1. The realism flags (``--ideal``, ``--realistic``, ``--realism``,
``--battery-soc``, default ``$SITL_REALISM``) apply to every vehicle, as to
one (`sitl.fleet`), and so do ``--wind``, ``--wind-drag`` and ``--gust``.
"""

from __future__ import annotations

import argparse

from protocol.link import parse_udp_url
from sitl.crtp.no_mavlink import NONE_URL
from sitl.fleet import FleetConfig, FleetVehicle
from sitl.physics.contact import DEFAULT_RADIUS_M
from sitl.physics.mocap import MocapConfig
from sitl.physics.realism import realism_from_args
from sitl.physics.wind import wind_from_args


def add_fleet_arguments(p: argparse.ArgumentParser) -> None:
    """The fleet options, on the ``sitl`` parser."""
    p.add_argument(
        "--vehicles",
        type=int,
        default=1,
        help="number of vehicles M (system ids 1..M); M > 1 runs a fleet",
    )
    p.add_argument(
        "--links",
        nargs="+",
        metavar="URL",
        help="fleet: one link per vehicle (default: --link's port + k - 1)",
    )
    p.add_argument(
        "--one-link",
        action="store_true",
        help="fleet: every vehicle on --link, routed by target system id",
    )
    p.add_argument(
        "--profiles", nargs="+", metavar="NAME", help="fleet: a profile per vehicle"
    )
    p.add_argument(
        "--contact-radius",
        type=float,
        default=DEFAULT_RADIUS_M,
        help="fleet: centres closer than this (m) are a collision",
    )


def _per_vehicle(name: str, values: list, m: int) -> list:
    if len(values) != m:
        raise ValueError(f"{name} has {len(values)} values: expected one per vehicle"
                         f" ({m})")  # fmt: skip
    return values


def fleet_links(link: str, m: int) -> list[str]:
    """``link`` with its port counted up for vehicles 1..m (``none`` for each)."""
    if link == NONE_URL:
        return [NONE_URL] * m
    url = parse_udp_url(link)
    return [f"{url.mode}:{url.host}:{url.port + k}" for k in range(m)]


def fleet_config_from_args(a: argparse.Namespace) -> FleetConfig:
    """The fleet configuration from parsed arguments.

    Raises:
        ValueError: a per-vehicle list of the wrong length, or bad values.
    """
    m = a.vehicles
    faults = {"--loss": a.loss, "--latency": a.latency, "--jitter": a.jitter,
              "--duplicate": a.duplicate, "--reorder": a.reorder,
              "--outage": a.outage, "--mocap-outage": a.mocap_outage,
              "--tlog": a.tlog, "--attitude-noise": a.attitude_noise}  # fmt: skip
    given = [name for name, value in faults.items() if value]
    if given:
        raise ValueError(f"{', '.join(given)}: not supported with --vehicles {m} "
                         "(a single-vehicle option)")  # fmt: skip
    if len(a.start) != 3 * m:
        raise ValueError(f"--start has {len(a.start)} numbers: expected X Y Z for "
                         f"each of the {m} vehicles ({3 * m})")  # fmt: skip
    starts = [tuple(a.start[3 * k : 3 * k + 3]) for k in range(m)]
    if a.one_link:
        links = [a.link] * m
    elif a.links:
        links = _per_vehicle("--links", a.links, m)
    else:
        links = fleet_links(a.link, m)
    profiles = [a.profile] * m
    if a.profiles:
        profiles = _per_vehicle("--profiles", a.profiles, m)
    vehicles = tuple(
        FleetVehicle(k + 1, starts[k], links[k], profiles[k]) for k in range(m)
    )
    return FleetConfig(
        vehicles=vehicles,
        speed=a.speed,
        one_link=a.one_link,
        contact_radius_m=a.contact_radius,
        mocap=MocapConfig(
            rate_hz=a.mocap_rate,
            noise_m=a.mocap_noise,
            latency_s=a.mocap_latency,
            dropout_p=a.mocap_dropout,
        ),
        signing_key=a.signing_key,
        duration_s=a.duration,
        seed=a.seed,
        realism=realism_from_args(a),
        battery_soc=a.battery_soc,
        wind=wind_from_args(a),
    )
