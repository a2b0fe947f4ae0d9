"""Benchmark: real-time factor of the emulator at full fidelity.

Full fidelity: 1 kHz physics, the onboard controller at the profile's
rates, the 100 Hz state machine and HOLD position controller, 100 Hz
motion capture, and every telemetry stream encoded and sent over a real
UDP socket to a listener on 127.0.0.1. The vehicle is armed and hovering
at 1 m in HOLD (so the controller works), and the clock is told to run
as fast as it can (speed 1e6): the real-time factor is vehicle seconds per
wall second, on one core (the loop is single-threaded).

For comparison the same process also times the vehicle core alone
(`Vehicle.step`, no MAVLink, the vehicle held in the air at 1 m by the
emulator's HOLD controller, whose own time is not counted): the ratio says
what the MAVLink side costs. Each profile runs twice: ideal (no realism
effect) and realistic (every effect of `sitl.physics.realism` on); the last
column is the realistic emulator's speed over the ideal one's, same process.
Both runs must end in the air (a vehicle resting on the ground costs less
and would flatter the figure; the run fails if it does not). The ``cpu``
column is the full emulator's factor on the process's CPU time: on a
machine shared with other work it is what one core of its own would give.
Medians over ``--repeats`` runs of ``--seconds`` vehicle seconds each.

    python tools/bench_sitl.py [--seconds 10] [--repeats 5]
"""

from __future__ import annotations

import argparse
import platform
import socket
import statistics
import time

from sitl.firmware.commander import LegacySetpoint
from sitl.physics.realism import Realism
from sitl.profile import load_profile, profile_names
from sitl.px4.autopilot import setpoint_toward
from sitl.px4.thrust_command import VehicleThrust
from sitl.runner import Sitl, SitlConfig
from sitl.vehicle import Vehicle


def _drain(sink: socket.socket) -> int:
    """Read every waiting datagram; how many."""
    count = 0
    while True:
        try:
            sink.recv(4096)
        except BlockingIOError:
            return count
        count += 1


def full_sitl(
    profile: str, seconds: float, realism: Realism
) -> tuple[float, float, int]:
    """Real-time factors of the whole emulator (wall, CPU), and messages received."""
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)  # drains, never decodes
    sink.bind(("127.0.0.1", 0))
    sink.setblocking(False)
    port = sink.getsockname()[1]
    config = SitlConfig(
        profile=profile, link=f"udpout:127.0.0.1:{port}", speed=1e6,
        start_world=(0.0, 0.0, 1.0), duration_s=seconds, realism=realism,
    )  # fmt: skip
    sitl = Sitl(config)
    sitl.server.sm.request_arm(0.0, landed=True, blocked="", force=True)
    received = 0
    t0, c0 = time.perf_counter(), time.process_time()
    while sitl.vehicle.t < seconds:
        sitl.receive(0.0)
        sitl.advance(min(seconds, sitl.vehicle.t + 0.02))
        received += _drain(sink)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    received += _drain(sink)
    sitl.close()
    sink.close()
    _check_airborne(sitl.vehicle, profile, realism)
    return sitl.vehicle.t / wall, sitl.vehicle.t / cpu, received


def core_only(profile: str, seconds: float, realism: Realism) -> float:
    """Real-time factor of `Vehicle.step` alone, hovering at 1 m.

    The motors start at hover thrust; every 10 ms the HOLD controller
    (`sitl.px4.autopilot`, through the vehicle's own thrust path) gives the
    setpoint, outside the timed step.
    """
    p = load_profile(profile)
    v = Vehicle(p, (0.0, 0.0, 1.0), realism=realism)
    v.set_state((0.0, 0.0, 1.0), motor_thrusts_n=[p.weight_n / 4.0] * 4)
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    hold, still = (0.0, 0.0, 1.0), (0.0, 0.0, 0.0)
    spent = 0.0
    for _ in range(int(seconds * 100)):
        v.set_setpoint(setpoint_toward(p, v.position_world, v.velocity_world,
                                       v.euler_world()[2], hold, still, 0.0,
                                       VehicleThrust.of(v).command_for))  # fmt: skip
        t0 = time.perf_counter()
        v.step(10)
        spent += time.perf_counter() - t0
    _check_airborne(v, profile, realism)
    return v.t / spent


def _check_airborne(v: Vehicle, profile: str, realism: Realism) -> None:
    """Refuse a run that did not end hovering near 1 m (its figure would lie)."""
    z = v.position_world[2]
    if v.landed or abs(z - 1.0) > 0.1:
        raise SystemExit(f"bench_sitl: {profile} {realism.label} ended at "
                         f"z = {z:.3f} m, not hovering at 1 m")  # fmt: skip


def main() -> None:
    """Print medians and the ratio of core to full emulator speed."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    machine = platform.processor() or platform.machine()
    print(f"{machine}, python {platform.python_version()}; "
          f"{args.repeats} x {args.seconds:g} vehicle s")  # fmt: skip
    print(f"{'profile':10s} {'realism':10s} {'full (x real time)':>20s} "
          f"{'cpu':>6s} {'core only':>10s} {'core/full':>10s} "
          f"{'msgs/vehicle s':>15s} {'full vs ideal':>14s}")  # fmt: skip
    for name in profile_names():
        ideal_full = None
        for realism in (Realism.ideal(), Realism.realistic()):
            full, cpu, core, msgs = [], [], [], []
            for _ in range(args.repeats):
                factor, on_cpu, received = full_sitl(name, args.seconds, realism)
                full.append(factor)
                cpu.append(on_cpu)
                msgs.append(received / args.seconds)
                core.append(core_only(name, args.seconds, realism))
            f, c = statistics.median(full), statistics.median(core)
            ideal_full = ideal_full or f
            label, ratio = realism.label, f / ideal_full
            print(f"{name:10s} {label:10s} {f:20.1f} {statistics.median(cpu):6.1f} "
                  f"{c:10.1f} {c / f:10.2f} {statistics.median(msgs):15.0f} "
                  f"{ratio:14.2f}")  # fmt: skip
    print("target: full >= 20x real time on one core")


if __name__ == "__main__":
    main()
