"""Benchmark: quality of flight on the thesis missions in the SITL.

Each mission is flown by the real runner against a real SITL process over
UDP on 127.0.0.1 (the 2014 Crazyflie profile, accelerated ``--speed``),
with a 5 % thrust-map mismatch (the runner believes the motors give 5 %
more force than they do), once per position source:

- ``mocap``: motion capture with 1 mm noise and 10 ms latency (the rows
  this benchmark always printed);
- ``vehicle``: no motion capture (``sitl --no-mocap``), the vehicle's own
  estimate (LOCAL_POSITION_NED, 50 Hz) with the same 1 mm and 10 ms
  (``--estimate-noise``, ``--estimate-latency``), flown ``--position
  vehicle``.

Printed per mission and source: outcome, tracking RMS and max error
against the plan over the mission segment (against the runner's estimate,
as the summary has it), final error after the hold, and the guidance
tick cost (estimate + track + attitude + encode, wall time, median and
99th percentile), measured in the same process by replaying the flown
states through the guidance pieces (per mission: the same for both).

    python tools/bench_tracking.py [--speed 4] [--missions table_4_2 table_4_3]
        [--sources mocap vehicle]

Targets: RMS <= 2 cm, max <= 5 cm, tick <= 1 ms median.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from offboard.demo.sitl_process import running_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.position_source import PositionSource
from offboard.flight.runner import Runner
from offboard.flight.summary import FlightSummary
from offboard.flight.vehicle_link import OWN_COMPID, OWN_SYSID
from offboard.flight_plan import Reference
from offboard.guidance.estimation import ObserverParams, VelocityObserver
from offboard.guidance.step import Guidance
from offboard.guidance.thrust_map import load_thrust_map
from offboard.mission.file import load_mission
from offboard.planning import plan
from protocol.codec import Codec
from protocol.enums import MavComponent
from protocol.messages import SetAttitudeTarget

IMPAIRED = {
    PositionSource.MOCAP: ("--mocap-noise", "0.001", "--mocap-latency", "0.01"),
    PositionSource.VEHICLE: ("--no-mocap", "--estimate-noise", "0.001",
                             "--estimate-latency", "0.01"),
}  # fmt: skip
"""The SITL flags of each position source's row: the same noise and latency."""


def fly(mission: str, speed: float, source: PositionSource) -> FlightSummary:
    """One flight with the benchmark's impairments; the runner's summary."""
    runner = Runner(FlyConfig(mission=mission, connect="udpin:127.0.0.1:0",
                              thrust_scale=1.05, position=source))  # fmt: skip
    link = f"udpout:127.0.0.1:{runner.link.local_address[1]}"
    start = runner.mission.start_position
    with running_sitl([link], [(start[0], start[1], 0.0)], speed=speed,
                      extra=IMPAIRED[source]):  # fmt: skip
        return runner.run()


def tick_cost(mission_name: str, ticks: int = 2000) -> tuple[float, float]:
    """Median and p99 wall cost (ms) of estimate + track + attitude + encode."""
    mission = load_mission(mission_name)
    p = plan(mission)
    guidance = Guidance(mission.vehicle, load_thrust_map("cf1-2014"))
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
        codec.encode(SetAttitudeTarget(
            time_boot_ms=int(t * 1000), target_system=1,
            target_component=MavComponent.AUTOPILOT,
            type_mask=sp.type_mask, q_ned_frd=tuple(map(float, sp.q_ned_frd)),
            thrust=float(sp.thrust),
        ))  # fmt: skip
        costs.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(costs), 1e3 * float(np.percentile(costs, 99))


def main() -> None:
    """Fly each mission, print the figures against the targets."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--speed", type=float, default=4.0)
    parser.add_argument("--missions", nargs="+", default=["table_4_2", "table_4_3"])
    parser.add_argument("--sources", nargs="+", default=["mocap", "vehicle"],
                        choices=[s.value for s in IMPAIRED])  # fmt: skip
    args = parser.parse_args()
    print("impairments: position noise 1 mm, latency 10 ms (mocap, or the "
          "vehicle's own estimate without mocap), thrust map +5 %; "
          f"SITL cf1-2014 at {args.speed:g}x")  # fmt: skip
    head = f"{'rms cm':>7s} {'max cm':>7s} {'final cm':>8s} {'tick ms':>8s}"
    print(f"{'mission':10s} {'position':8s} {'outcome':10s} {head} {'p99 ms':>7s}")
    for name in args.missions:
        med, p99 = tick_cost(name)
        for source in map(PositionSource, args.sources):
            s = fly(name, args.speed, source)
            print(f"{name:10s} {source.value:8s} {s.outcome.value:10s} "
                  f"{100 * s.tracking_rms_m:7.2f} {100 * s.tracking_max_m:7.2f} "
                  f"{100 * s.final_error_m:8.2f} {med:8.3f} {p99:7.3f}")  # fmt: skip
    print("targets: rms <= 2 cm, max <= 5 cm, tick <= 1 ms median")


if __name__ == "__main__":
    main()
