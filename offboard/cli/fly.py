"""``offboard fly MISSION --connect URL``: fly a mission over MAVLink or CRTP.

``--connect udpin:HOST:PORT`` / ``udpout:HOST:PORT`` flies a PX4-style
vehicle over MAVLink; ``udp://HOST:PORT`` or ``radio://DEV/CH/RATE/ADDR``
a Crazyflie over CRTP through cflib (`offboard.flight.link.link_choice`;
``--tlog`` then writes a CRTP packet log, `protocol.crtp.packet_log`).

The vehicle flown is ``--vehicle NAME|FILE|px4`` (``docs/vehicles.md``), or
without it ``--profile NAME``, the Crazyflie of that thrust map (default
``cf1-2014``); the mission's ``[vehicle]`` must fit it. Position from
``--position auto|mocap|vehicle``; over CRTP ``--mocap udpin:HOST:PORT``
takes a lab's motion-capture ODOMETRY from its own socket, flies on it and
forwards it to the Crazyflie as external position. Progress goes to
stderr, the summary to stdout (``--json``: one object). The mission is
planned with the flight's margins before the vehicle is dialled; a fixed-tf
mission feasible as written but not with them ends ``margins_infeasible``
with the minimum tf under them, and ``--stretch`` flies it at that tf + 1 %
(`offboard.flight_plan.stretch`). Exit codes: 0 completed, 130 interrupted
(landed first), 3 solver trouble in planning (``solver_failed``), 1 any
other outcome, 2 bad input (a mission that does not fit the vehicle
included).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import threading
from pathlib import Path

from offboard.cli.common import EXIT_BAD_INPUT, print_error, stop_on_signals
from offboard.errors import InputError
from offboard.flight.config import FlyConfig
from offboard.flight.position_source import PositionSource
from offboard.flight.runner import Runner
from offboard.guidance.attitude import YawMode
from offboard.guidance.thrust_map import thrust_map_names
from offboard.mission.model import MissionError
from offboard.planning.backends import BACKENDS
from offboard.replanning.replanner import Arrival, ReplanSettings
from protocol.errors import ProtocolError


def add_fly_parser(sub) -> None:
    """The ``fly`` subcommand on the ``offboard`` parser."""
    f = sub.add_parser("fly", help="fly a mission on a vehicle (MAVLink or CRTP)")
    f.add_argument("mission", help="mission file or shipped name")
    f.add_argument(
        "--connect",
        default="udpin:0.0.0.0:14540",
        help="MAVLink: udpin:HOST:PORT (listen) or udpout:HOST:PORT; CRTP through "
        "cflib: udp://HOST:PORT (a simulator) or radio://0/80/2M/E7E7E7E7E7",
    )
    f.add_argument(
        "--profile",
        default="cf1-2014",
        choices=thrust_map_names(),
        help="the Crazyflie flown: its thrust map and vehicle file (as --vehicle)",
    )
    f.add_argument(
        "--vehicle",
        metavar="NAME|FILE|px4",
        help="the vehicle flown: a shipped vehicle, a vehicle file, or px4 (its "
        "MPC_THR_HOVER read from it); default: --profile",
    )
    f.add_argument(
        "--position",
        choices=[p.value for p in PositionSource],
        default=PositionSource.AUTO.value,
        help="position from motion capture, the vehicle's own estimate, or "
        "mocap when it streams (auto)",
    )
    f.add_argument(
        "--mocap",
        metavar="udpin:HOST:PORT",
        help="over CRTP: motion-capture ODOMETRY arrives here; flown on "
        "(--position auto takes it) and sent to the Crazyflie as external position",
    )
    f.add_argument("--rate", type=float, default=100.0, help="setpoints per s")
    f.add_argument("--sysid", type=int, help="the vehicle's system id")
    f.add_argument("--tlog", type=Path,
                   help="write the traffic here: a tlog, or over CRTP a CRTP "
                   "packet log")  # fmt: skip
    f.add_argument("--signing-key", type=Path, help="MAVLink 2 signing key file")
    f.add_argument("--yaw", choices=[m.name.lower() for m in YawMode], default="hold")
    f.add_argument("--json", action="store_true", help="print the summary as JSON")
    f.add_argument("--record", type=Path, help="write a Rerun recording (.rrd)")
    f.add_argument(
        "--stretch",
        action="store_true",
        help="a fixed-tf mission infeasible with the flight's margins (outcome "
        "margins_infeasible): fly it at the minimum tf under them + 1 %%, "
        "waypoint and corridor times scaled with tf; else no effect",
    )
    f.add_argument("--viewer", help="also stream live to a Rerun viewer at this URL")
    _replan_flags(f)


def _replan_flags(f) -> None:
    """``--replan`` and friends (`offboard.replanning`)."""
    f.add_argument(
        "--replan",
        type=float,
        nargs="?",
        const=20.0,
        metavar="HZ",
        help="replan the mission in flight (default off; 20 Hz alone)",
    )
    f.add_argument(
        "--replan-backend",
        choices=tuple(BACKENDS),
        default="clarabel",
        help="solver of the replans",
    )
    f.add_argument(
        "--replan-qp-solver",
        default="osqp",
        help="qpsolvers solver of the QP backend (warm-started)",
    )
    f.add_argument(
        "--arrival",
        choices=[a.value for a in Arrival],
        default="fixed",
        help="keep the arrival time or re-minimise it",
    )
    f.add_argument(
        "--replan-failures",
        type=int,
        default=20,
        help="rejections in a row before holding (REPLAN_FAILED)",
    )
    f.add_argument(
        "--target-sysid",
        type=int,
        help="follow FOLLOW_TARGET from this system (needs --replan)",
    )
    f.add_argument(
        "--target-link",
        default="udpin:0.0.0.0:14560",
        help="where FOLLOW_TARGET arrives (its own socket)",
    )
    f.add_argument(
        "--target-offset",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="m, world, added to the target",
    )


def replan_settings(args: argparse.Namespace) -> ReplanSettings | None:
    """The ``--replan`` flags as settings; None without ``--replan``."""
    if args.replan is None:
        if args.target_sysid is not None:
            raise InputError("--target-sysid", args.target_sysid, "with --replan")
        return None
    return ReplanSettings(
        rate_hz=args.replan, arrival=Arrival(args.arrival),
        backend=args.replan_backend, qp_solver=args.replan_qp_solver,
        max_failures=args.replan_failures,
    )  # fmt: skip


def run_fly(args: argparse.Namespace) -> int:
    """``offboard fly``: returns the exit code of the outcome."""
    config = FlyConfig(
        mission=args.mission, connect=args.connect, profile=args.profile,
        rate_hz=args.rate, sysid=args.sysid, tlog=args.tlog,
        signing_key=args.signing_key, yaw_mode=YawMode[args.yaw.upper()],
        record=args.record, viewer=args.viewer,
        position=PositionSource(args.position), vehicle=args.vehicle,
        mocap=args.mocap, stretch=args.stretch,
    )  # fmt: skip
    stop = threading.Event()
    try:
        config = dataclasses.replace(
            config, replan=replan_settings(args), target_sysid=args.target_sysid,
            target_offset=tuple(args.target_offset), target_link=args.target_link,
        )  # fmt: skip
        runner = Runner(config, stop, lambda text: print(text, file=sys.stderr))
    except (MissionError, ValueError, OSError, ProtocolError) as exc:
        print_error(args, "bad_input", str(exc))
        return EXIT_BAD_INPUT
    stop_on_signals(stop)
    summary = runner.run()
    if args.json:
        print(json.dumps(summary.to_json()))
    else:
        print("\n".join(summary.text_lines()))
    return summary.outcome.exit_code
