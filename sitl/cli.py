"""The ``sitl`` command: run one emulated Crazyflie as a MAVLink vehicle.

    sitl [--profile cf1-2014|cf21] [--link udpout:127.0.0.1:14540] [--speed K]
         [--mocap-rate HZ] [--mocap-noise M] [--signing-key FILE] [--tlog FILE]
         [--loss P] [--latency S] [--jitter S] [--duplicate P] [--reorder P]
         [--outage T1:T2 ...] [--mocap-outage T1:T2 ...]   (sitl.fault_cli)
         [--no-mocap] [--estimate-noise M] [--estimate-latency S]
                                               (sitl.physics.estimate)
         [--crtp udp:HOST:PORT]   (CRTP too, sitl.crtp; --link none: CRTP only)
         [--mocap-out udpout:HOST:PORT]   (the mocap's ODOMETRY on its own socket)
         [--ideal | --realistic | --realism EFFECT,...] [--battery-soc S]
                                               (sitl.physics.realism)

It runs until interrupted (SIGINT or SIGTERM end it cleanly, closing the
socket and the tlog) and logs one line per state change to stderr.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from protocol.errors import ProtocolError
from sitl.crtp.no_mavlink import NONE_URL
from sitl.fault_cli import (
    add_fault_arguments,
    impairment_from_args,
    mocap_outages_from_args,
)
from sitl.fleet import Fleet, FleetConfig
from sitl.fleet_cli import add_fleet_arguments, fleet_config_from_args
from sitl.physics.estimate import add_estimate_arguments, estimate_from_args
from sitl.physics.mocap import MocapConfig
from sitl.physics.realism import add_realism_arguments, realism_from_args
from sitl.physics.wind import add_wind_arguments, wind_from_args
from sitl.profile import ProfileError, profile_names
from sitl.px4.server import ServerConfig
from sitl.runner import Sitl, SitlConfig


def build_parser() -> argparse.ArgumentParser:
    """The ``sitl`` command's argument parser (every flag of the module docstring)."""
    p = argparse.ArgumentParser(prog="sitl", description=__doc__.split("\n")[0])
    p.add_argument("--profile", default="cf21", choices=profile_names())
    p.add_argument(
        "--link",
        default="udpout:127.0.0.1:14540",
        help="udpout:HOST:PORT (send to a listener) or udpin:HOST:PORT; "
        "none: no MAVLink (CRTP only, with --crtp)",
    )
    p.add_argument(
        "--crtp",
        metavar="udp:HOST:PORT",
        help="also serve CRTP, the Crazyflie's own protocol, for cflib "
        "(udp://HOST:PORT); with --vehicles M, vehicle k on PORT + k - 1",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=1.0,
        help="vehicle time runs K times faster than wall time",
    )
    p.add_argument(
        "--mocap-out",
        metavar="udpout:HOST:PORT",
        help="send the motion capture (ODOMETRY of the mocap component only) "
        "there instead of on --link, as a lab's mocap streams to the offboard "
        "computer (with --link none: a Crazyflie in a mocap lab)",
    )
    p.add_argument("--mocap-rate", type=float, default=100.0, help="Hz")
    p.add_argument("--mocap-noise", type=float, default=0.001, help="m, per axis")
    p.add_argument("--mocap-latency", type=float, default=0.0, help="s")
    p.add_argument(
        "--mocap-dropout",
        type=float,
        default=0.0,
        help="probability that a sample is lost",
    )
    p.add_argument(
        "--attitude-noise",
        type=float,
        default=0.0,
        help="rad, std of the attitude estimate's noise (0: ideal)",
    )
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument(
        "--start",
        type=float,
        nargs="+",
        default=(0.0, 0.0, 0.0),
        metavar="X Y Z",
        help="start position, world m (z up); X Y Z per vehicle with --vehicles",
    )
    p.add_argument("--signing-key", type=Path)
    p.add_argument("--tlog", type=Path)
    p.add_argument(
        "--duration",
        type=float,
        default=float("inf"),
        help="stop after this much vehicle time, s",
    )
    p.add_argument("--seed", type=int)
    add_fault_arguments(p)
    add_fleet_arguments(p)
    add_wind_arguments(p)
    add_estimate_arguments(p)
    add_realism_arguments(p)
    return p  # fmt: skip


def config_from_args(a: argparse.Namespace) -> SitlConfig:
    """The run configuration from parsed arguments."""
    if len(a.start) != 3:
        raise ValueError(f"--start {a.start}: expected X Y Z")
    if a.link == NONE_URL and not a.crtp:
        raise ValueError("--link none: expected --crtp (the vehicle must speak)")
    if a.mocap_out is not None:
        check_mocap_out(a)
    return SitlConfig(
        profile=a.profile,
        link=a.link,
        speed=a.speed,
        mocap=MocapConfig(
            rate_hz=a.mocap_rate,
            noise_m=a.mocap_noise,
            latency_s=a.mocap_latency,
            dropout_p=a.mocap_dropout,
            outages=mocap_outages_from_args(a),
            enabled=not a.no_mocap,
        ),
        attitude_noise_rad=a.attitude_noise,
        server=ServerConfig(system_id=a.sysid),
        start_world=tuple(a.start),
        signing_key=a.signing_key,
        tlog=a.tlog,
        duration_s=a.duration,
        seed=a.seed,
        link_impairment=impairment_from_args(a),
        wind=wind_from_args(a),
        estimate=estimate_from_args(a),
        crtp=a.crtp,
        realism=realism_from_args(a),
        battery_soc=a.battery_soc,
        mocap_out=a.mocap_out,
    )


def check_mocap_out(a: argparse.Namespace) -> None:
    """``--mocap-out``: a ``udpout:`` URL, with motion capture on, one vehicle.

    Raises:
        ValueError: naming the flag, its value and what was expected.
    """
    if not str(a.mocap_out).startswith("udpout:"):
        raise ValueError(f"--mocap-out {a.mocap_out!r}: expected udpout:HOST:PORT")
    if a.no_mocap:
        raise ValueError("--mocap-out with --no-mocap: expected one of them")


def with_crtp(config: FleetConfig, a: argparse.Namespace) -> FleetConfig:
    """A fleet's config with ``--crtp``: a port per vehicle (``--link none``: only)."""
    if a.link == NONE_URL and not a.crtp:
        raise ValueError("--link none: expected --crtp (the vehicles must speak)")
    return dataclasses.replace(config, crtp=a.crtp)


def with_own_estimate(config: FleetConfig, a: argparse.Namespace) -> FleetConfig:
    """A fleet's config with ``--no-mocap`` and the estimate's noise and latency."""
    mocap = dataclasses.replace(config.mocap, enabled=not a.no_mocap)
    return dataclasses.replace(config, mocap=mocap, estimate=estimate_from_args(a))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sitl`` console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        if args.vehicles > 1:
            if args.mocap_out is not None:
                raise ValueError("--mocap-out: expected one vehicle (--vehicles 1)")
            config = with_own_estimate(fleet_config_from_args(args), args)
            sitl = Fleet(with_crtp(config, args))
        else:
            sitl = Sitl(config_from_args(args))
    except (ValueError, ProtocolError, ProfileError, OSError) as exc:
        print(f"sitl: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    sitl.run(stop)
    return 0


if __name__ == "__main__":
    sys.exit(main())
