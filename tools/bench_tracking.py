"""Benchmark: quality of flight on the thesis missions in the SITL, per link.

Each mission is flown by the real runner against a real SITL process over
UDP on 127.0.0.1 (accelerated ``--speed``, every ``--profiles``), with a
5 % thrust-map mismatch (the runner believes the motors give 5 % more force
than they do), once per link and position source:

- ``mavlink mocap``: motion capture with 1 mm noise and 10 ms latency (the
  rows this benchmark always printed);
- ``mavlink vehicle``: no motion capture (``sitl --no-mocap``), the
  vehicle's own estimate (LOCAL_POSITION_NED, 50 Hz) with the same 1 mm and
  10 ms (``--estimate-noise``, ``--estimate-latency``), flown ``--position
  vehicle``;
- ``crtp vehicle``: a Crazyflie that speaks CRTP only (``sitl --link none
  --crtp``), flown through cflib (``udp://``) on its ``stateEstimate`` log
  (100 Hz) with the same 1 mm and 10 ms.

Printed per row: outcome, tracking RMS and max error against the plan over
the mission segment (against the runner's estimate, as the summary has
it), final error after the hold, the setpoint rate achieved and the
median in-flight tick cost (the runner's own, link send included); for
CRTP also cflib's connect (TOCs read, every parameter read, wall ms) and
the setpoint and log rates in the CRTP packet log (per vehicle second).
Per mission, the guidance tick cost (estimate + track + attitude +
encode, wall time, median and 99th percentile) measured in the same
process by replaying the flown states through the guidance pieces, with
each link's encoding (a SET_ATTITUDE_TARGET frame, or the legacy setpoint
cflib packs).

    python tools/bench_tracking.py [--speed 4] [--missions table_4_2 table_4_3]
        [--rows mavlink:mocap mavlink:vehicle crtp:vehicle] [--profiles cf1-2014 cf21]
        [--random N]

``--random N`` adds, per profile, N seeded thesis-like missions
(``tools/thesis_like.py``: start and goal at rest anywhere in the thesis
room, one or two waypoints, tf 3.5-6 s; seeds 0, 1, ...) flown on the first
row only; a mission that the flight's margins make infeasible at its tf
(``margins_infeasible``) is counted and the next seed drawn, so N are
flown. Then one line per profile over every mission flown: the worst
figure of each column and how many missions meet each target.

The SITL flies its default vehicle: every realism effect on
(docs/sitl.md); ``--sitl-args=--ideal`` flies the idealised one.

Targets: RMS <= 2 cm, max <= 5 cm in the mission segment, take-off and
landing max <= 5 cm, final hover error <= 2 cm, tick <= 1 ms median.
"""

from __future__ import annotations

import argparse
import math
import statistics
import struct
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from crtp_harness import crtp_flight, log_samples, mission_for, setpoint_rate_hz
from thesis_like import thesis_like_mission

from offboard.demo.sitl_process import running_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.link import LinkKind
from offboard.flight.link.legacy_setpoint import cflib_setpoint
from offboard.flight.link.vehicle_link import OWN_COMPID, OWN_SYSID
from offboard.flight.outcome import FlightEnded
from offboard.flight.position_source import PositionSource
from offboard.flight.runner import Runner
from offboard.flight.summary import FlightSummary
from offboard.flight_plan import Reference
from offboard.guidance.estimation import ObserverParams, VelocityObserver
from offboard.guidance.step import Guidance
from offboard.guidance.thrust_map import load_thrust_map
from offboard.mission.file import load_mission
from offboard.planning import plan
from protocol.codec import Codec
from protocol.crtp.packet_log import RECEIVED, read_packet_log
from protocol.crtp.payloads import RPYT
from protocol.enums import MavComponent
from protocol.messages import SetAttitudeTarget

ESTIMATE = ("--estimate-noise", "0.001", "--estimate-latency", "0.01")
IMPAIRED = {
    (LinkKind.MAVLINK, PositionSource.MOCAP): ("--mocap-noise", "0.001",
                                               "--mocap-latency", "0.01"),
    (LinkKind.MAVLINK, PositionSource.VEHICLE): ("--no-mocap", *ESTIMATE),
    (LinkKind.CRTP, PositionSource.VEHICLE): ESTIMATE,
}  # fmt: skip
"""The SITL flags of each row (link, position source): the same noise and latency."""


@dataclass
class Flown:
    """One row: the summary, and over CRTP what cflib and the packet log say."""

    summary: FlightSummary
    connect_ms: tuple[float, float] | None = None
    setpoint_hz: float | None = None
    log_hz: float | None = None


SITL_ARGS: list[str] = []
"""Extra SITL flags for every flight (``--sitl-args``)."""


def fly_mavlink(mission: str, speed: float, source: PositionSource,
                profile: str) -> Flown:  # fmt: skip
    """One MAVLink flight with the row's impairments."""
    runner = Runner(FlyConfig(mission=mission, connect="udpin:127.0.0.1:0",
                              thrust_scale=1.05, position=source,
                              profile=profile))  # fmt: skip
    link = f"udpout:127.0.0.1:{runner.link.local_address[1]}"
    start = runner.mission.start_position
    with running_sitl([link], [(start[0], start[1], 0.0)], speed=speed,
                      profile=profile,
                      extra=[*IMPAIRED[LinkKind.MAVLINK, source],
                             *SITL_ARGS]):  # fmt: skip
        return Flown(runner.run())


def fly_crtp(mission: str, speed: float, profile: str, folder: Path) -> Flown:
    """One flight through cflib against a CRTP-only SITL; its packet log read."""
    log = folder / "bench.crtplog"
    with crtp_flight(mission, profile, speed=speed, thrust_scale=1.05, tlog=log,
                     sitl_args=[*IMPAIRED[LinkKind.CRTP, PositionSource.VEHICLE],
                                *SITL_ARGS],
                     position=PositionSource.VEHICLE) as flight:  # fmt: skip
        summary = flight.runner.run()
        crtp = flight.runner.vehicle
        ids = [lc.id for lc in crtp.log_configs.values()]
    packets = read_packet_log(log)
    _, setpoint_hz, _ = setpoint_rate_hz(packets)
    received = [p.data for p in packets if p.direction == RECEIVED]
    t = [s.t for s in log_samples(received, ids[0])]
    log_hz = (len(t) - 1) / (t[-1] - t[0]) if len(t) > 1 else float("nan")
    connect = (1e3 * (crtp.connected_s or np.nan), 1e3 * (crtp.params_s or np.nan))
    return Flown(summary, connect, setpoint_hz, log_hz)


def fly_row(mission: str, speed: float, link: LinkKind, source: PositionSource,
            profile: str, folder: Path) -> Flown:  # fmt: skip
    """The row's flight."""
    if link is LinkKind.CRTP:
        return fly_crtp(mission, speed, profile, folder)
    return fly_mavlink(mission, speed, source, profile)


def tick_cost(mission_name: str, profile: str, link: LinkKind,
              ticks: int = 2000) -> tuple[float, float]:  # fmt: skip
    """Median and p99 wall cost (ms) of estimate + track + attitude + encode."""
    mission = load_mission(mission_name)
    p = plan(mission)
    guidance = Guidance(mission.vehicle, load_thrust_map(profile))
    observer = VelocityObserver(ObserverParams())
    codec = Codec(OWN_SYSID, OWN_COMPID)
    rng = np.random.default_rng(1)
    observer.initialize(0.0, p.position[0])
    costs = []
    for k in range(1, ticks):
        t = k * 0.01
        pos, vel, u = p.sample(t % p.tf)
        t0 = time.perf_counter()
        observer.update(t, pos + rng.normal(0, 0.001, 3))
        est = observer.estimate(t)
        sp = guidance.step(t, Reference(pos, vel, u, "mission"), est, 0.0)
        observer.predict(t, sp.u_world + mission.gravity)
        if link is LinkKind.CRTP:  # what cflib's send_setpoint packs
            c = cflib_setpoint(sp, 0.0)
            struct.pack("<B", 0x30) + RPYT.pack(c.roll_deg, -c.pitch_deg,
                                                c.yaw_rate_deg_s, c.thrust)  # fmt: skip
        else:
            codec.encode(SetAttitudeTarget(
                time_boot_ms=int(t * 1000), target_system=1,
                target_component=MavComponent.AUTOPILOT,
                type_mask=sp.type_mask, q_ned_frd=tuple(map(float, sp.q_ned_frd)),
                thrust=float(sp.thrust),
            ))  # fmt: skip
        costs.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(costs), 1e3 * float(np.percentile(costs, 99))


def _row(name: str, profile: str, link: LinkKind, source: PositionSource,
         flown: Flown, cost: tuple[float, float]) -> str:  # fmt: skip
    s = flown.summary
    seg = s.segment_max_m
    line = (f"{name:16s} {profile:8s} {link.value:7s} {source.value:8s} "
            f"{s.outcome.value:10s} {100 * s.tracking_rms_m:7.2f} "
            f"{100 * s.tracking_max_m:7.2f} {100 * seg.get('takeoff', math.nan):7.2f} "
            f"{100 * seg.get('land', math.nan):7.2f} {100 * s.final_error_m:8.2f} "
            f"{s.loop.rate_hz or 0:7.1f} {s.loop.tick_cost_median_ms or 0:8.3f} "
            f"{cost[0]:8.3f} {cost[1]:7.3f}")  # fmt: skip
    if flown.connect_ms is not None:
        toc, params = flown.connect_ms
        line += (f"   connect {toc:.0f}/{params:.0f} ms, setpoints "
                 f"{flown.setpoint_hz:.1f}/s, log {flown.log_hz:.1f}/s")  # fmt: skip
    return line


TARGETS_CM = {"rms": 2.0, "max": 5.0, "takeoff": 5.0, "land": 5.0, "final": 2.0}
"""The issue's targets, cm, per column of `_figures`."""


def _figures(s: FlightSummary) -> dict[str, float]:
    """The figures a target applies to, cm (NaN where the flight has none)."""
    seg = s.segment_max_m
    return {"rms": 100 * s.tracking_rms_m, "max": 100 * s.tracking_max_m,
            "takeoff": 100 * seg.get("takeoff", math.nan),
            "land": 100 * seg.get("land", math.nan),
            "final": 100 * s.final_error_m}  # fmt: skip


def _aggregate(profile: str, flown: list[FlightSummary], skipped: int) -> str:
    """Worst figure and missions meeting each target, over the missions flown."""
    done = [s for s in flown if s.outcome.value == "completed"]
    parts = [f"{profile:8s} {len(done)}/{len(flown)} completed"
             f" ({skipped} margins_infeasible skipped):"]  # fmt: skip
    for key, target in TARGETS_CM.items():
        values = [_figures(s)[key] for s in done]
        ok = sum(v <= target for v in values)
        worst = max(values) if values else math.nan
        median = statistics.median(values) if values else math.nan
        parts.append(f"{key} median {median:.2f} worst {worst:.2f} cm, "
                     f"{ok}/{len(done)} <= {target:g}")  # fmt: skip
    return "\n    ".join(parts)


def _random_missions(profile: str, count: int, folder: Path):
    """Up to ``count`` thesis-like missions the flight's margins allow.

    Seeds 0, 1, ... (at most ``4 count`` draws); also returns how many were
    skipped as margins-infeasible.
    """
    missions, skipped, seed = [], 0, 0
    while len(missions) < count and seed < 4 * count:
        path = thesis_like_mission(seed, profile, folder)
        seed += 1
        runner = Runner(FlyConfig(mission=str(path), connect="udpin:127.0.0.1:0",
                                  profile=profile))  # fmt: skip
        try:
            runner.plan_mission()
        except FlightEnded:
            skipped += 1
            continue
        finally:
            runner.vehicle.close()
        missions.append(path)
    return missions, skipped


def main() -> None:
    """Fly each mission, print the figures against the targets."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--speed", type=float, default=4.0)
    parser.add_argument("--missions", nargs="*", default=["table_4_2", "table_4_3"])
    rows = [f"{k.value}:{s.value}" for k, s in IMPAIRED]
    parser.add_argument("--rows", nargs="+", default=rows, choices=rows,
                        help="link:position rows")  # fmt: skip
    parser.add_argument("--profiles", nargs="+", default=["cf1-2014", "cf21"],
                        choices=["cf1-2014", "cf21"])  # fmt: skip
    parser.add_argument("--random", type=int, default=0, metavar="N",
                        help="N seeded thesis-like missions per profile")  # fmt: skip
    parser.add_argument("--sitl-args", default="",
                        help="extra SITL flags, e.g. --sitl-args=--ideal")  # fmt: skip
    args = parser.parse_args()
    SITL_ARGS[:] = args.sitl_args.split()
    vehicle = " ".join(SITL_ARGS) or "realistic (default)"
    print("impairments: position noise 1 mm, latency 10 ms (mocap, or the "
          "vehicle's own estimate), thrust map +5 %; SITL at "
          f"{args.speed:g}x, {vehicle}")  # fmt: skip
    print(f"{'mission':16s} {'profile':8s} {'link':7s} {'position':8s} "
          f"{'outcome':10s} {'rms cm':>7s} {'max cm':>7s} {'to cm':>7s} "
          f"{'land cm':>7s} {'final cm':>8s} {'loop Hz':>7s} {'fly ms':>8s} "
          f"{'tick ms':>8s} {'p99 ms':>7s}")  # fmt: skip
    totals: dict[str, tuple[list[FlightSummary], int]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for profile in args.profiles:
            flown: list[FlightSummary] = []
            named = [(n, mission_for(n, profile, Path(tmp))) for n in args.missions]
            randoms, skipped = _random_missions(profile, args.random, Path(tmp))
            jobs = [(n, m, args.rows) for n, m in named]
            jobs += [(p.stem.removesuffix(f"_{profile}"), str(p), args.rows[:1])
                     for p in randoms]  # fmt: skip
            for name, mission, job_rows in jobs:
                for row in job_rows:
                    link, source = (
                        LinkKind(row.split(":")[0]),
                        PositionSource(row.split(":")[1]),
                    )
                    cost = tick_cost(mission, profile, link)
                    result = fly_row(mission, args.speed, link, source, profile,
                                     Path(tmp))  # fmt: skip
                    flown.append(result.summary)
                    print(_row(name, profile, link, source, result, cost), flush=True)
            totals[profile] = (flown, skipped)
    print(
        "fly ms: the runner's median tick in flight (link send included); tick "
        "ms / p99: the guidance replayed with the link's encoding; to / land: "
        "the take-off's and landing's largest error"
    )
    for profile, (flown, skipped) in totals.items():
        print(_aggregate(profile, flown, skipped))
    print("targets: rms <= 2 cm, max <= 5 cm, take-off and landing max <= 5 cm, "
          "final <= 2 cm, tick <= 1 ms median")  # fmt: skip


if __name__ == "__main__":
    main()
