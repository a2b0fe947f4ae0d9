"""Benchmark: real-time factor of the emulator at full fidelity.

Full fidelity: 1 kHz physics, the onboard controller at the profile's
rates, the 100 Hz state machine and HOLD position controller, 100 Hz
motion capture, and every telemetry stream encoded and sent over a real
UDP socket to a listener on 127.0.0.1. The vehicle is armed and hovering
at 1 m in HOLD (so the controller works), and the clock is told to run
as fast as it can (speed 1e6): the real-time factor is vehicle seconds per
wall second, on one core (the loop is single-threaded).

For comparison the same process also times the vehicle core alone
(`Vehicle.step`, no MAVLink): the ratio says what the MAVLink side costs.
Each profile runs twice: ideal (no realism effect) and realistic (every
effect of `sitl.physics.realism` on); the last column is the realistic
emulator's speed over the ideal one's, same process.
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
from sitl.firmware.thrust_map import hover_command
from sitl.physics.realism import Realism
from sitl.profile import load_profile, profile_names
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


def full_sitl(profile: str, seconds: float, realism: Realism) -> tuple[float, int]:
    """Real-time factor of the whole emulator, and messages received."""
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
    t0 = time.perf_counter()
    while sitl.vehicle.t < seconds:
        sitl.receive(0.0)
        sitl.advance(min(seconds, sitl.vehicle.t + 0.02))
        received += _drain(sink)
    wall = time.perf_counter() - t0
    received += _drain(sink)
    sitl.close()
    sink.close()
    return sitl.vehicle.t / wall, received


def core_only(profile: str, seconds: float, realism: Realism) -> float:
    """Real-time factor of `Vehicle.step` alone at hover thrust."""
    p = load_profile(profile)
    v = Vehicle(p, (0.0, 0.0, 1.0), realism=realism)
    u = int(round(hover_command(p)))
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    t0 = time.perf_counter()
    for _ in range(int(seconds * 100)):
        v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        v.step(10)
    return v.t / (time.perf_counter() - t0)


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
          f"{'core only':>12s} {'core/full':>10s} {'msgs/vehicle s':>15s} "
          f"{'full vs ideal':>14s}")  # fmt: skip
    for name in profile_names():
        ideal_full = None
        for realism in (Realism.ideal(), Realism.realistic()):
            full, core, msgs = [], [], []
            for _ in range(args.repeats):
                factor, received = full_sitl(name, args.seconds, realism)
                full.append(factor)
                msgs.append(received / args.seconds)
                core.append(core_only(name, args.seconds, realism))
            f, c = statistics.median(full), statistics.median(core)
            ideal_full = ideal_full or f
            label, ratio = realism.label, f / ideal_full
            print(f"{name:10s} {label:10s} {f:20.1f} {c:12.1f} {c / f:10.2f} "
                  f"{statistics.median(msgs):15.0f} {ratio:14.2f}")  # fmt: skip
    print("target: full >= 20x real time on one core")


if __name__ == "__main__":
    main()
