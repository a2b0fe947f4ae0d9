"""Fly a scripted target and send it as FOLLOW_TARGET over UDP.

    python tools/target_sim.py [--to udpout:127.0.0.1:14560] [--sysid 42]
        [--rate HZ] [--time-scale K] [--duration S]
        circle --center X Y Z --radius R --speed V
      | line --start X Y Z --end X Y Z --speed V          (back and forth)
      | walk --center X Y Z --half-size A B C --speed V --seed N

Positions are world m (x East, y North, z Up), speeds m/s; the message
uses the local convention of `offboard.replanning.target` (lat/lon = local NED
north/east in mm, alt = up in m, vel NED m/s). ``--time-scale K`` runs the
target K times faster than wall time, to match a SITL at ``--speed K``
(the runner stamps targets with the vehicle clock). `target_state` is the
pure motion, used by tests to know where the target was.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from offboard.replanning.target import follow_target_message
from protocol.codec import Codec
from protocol.link import UdpLink

TARGET_COMPID = 1


@dataclass(frozen=True)
class Script:
    """One scripted motion.

    Attributes:
        shape: "circle", "line" or "walk".
        center: circle centre, line start or walk centre, world m.
        extent: circle (radius, 0, 0); line end point; walk half sizes, m.
        speed: m/s along the path (walk: the speed of each leg).
        seed: random walk seed.
    """

    shape: str
    center: tuple[float, float, float]
    extent: tuple[float, float, float]
    speed: float
    seed: int = 0


def target_state(s: Script, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(position m, velocity m/s) of the target ``t`` s after its start."""
    c = np.asarray(s.center, float)
    if s.shape == "circle":
        r = s.extent[0]
        w = s.speed / r
        a = w * t
        pos = c + r * np.array([math.cos(a), math.sin(a), 0.0])
        return pos, s.speed * np.array([-math.sin(a), math.cos(a), 0.0])
    if s.shape == "line":
        end = np.asarray(s.extent, float)
        length = float(np.linalg.norm(end - c))
        u = (end - c) / length
        d = (s.speed * t) % (2 * length)
        forward = d <= length
        along = d if forward else 2 * length - d
        return c + u * along, s.speed * (u if forward else -u)
    if s.shape == "walk":
        return _walk(s, t)
    raise ValueError(f"shape = {s.shape!r}: expected circle, line or walk")


def _walk(s: Script, t: float) -> tuple[np.ndarray, np.ndarray]:
    """Straight legs at ``speed`` between random points of the box."""
    rng = np.random.default_rng(s.seed)
    c, half = np.asarray(s.center, float), np.asarray(s.extent, float)
    here, elapsed = c.copy(), 0.0
    while True:
        there = c + half * rng.uniform(-1.0, 1.0, 3)
        leg = float(np.linalg.norm(there - here))
        duration = leg / s.speed if leg > 0 else 0.0
        if elapsed + duration >= t and duration > 0:
            u = (there - here) / leg
            return here + u * s.speed * (t - elapsed), u * s.speed
        here, elapsed = there, elapsed + duration


def run(
    script: Script,
    to: str,
    sysid: int,
    rate_hz: float,
    time_scale: float,
    duration_s: float,
) -> int:
    """Send FOLLOW_TARGET at ``rate_hz`` (target time) for ``duration_s``; count."""
    sent = 0
    with UdpLink(to, Codec(sysid, TARGET_COMPID)) as link:
        start = time.monotonic()
        while True:
            t = (time.monotonic() - start) * time_scale
            if t > duration_s:
                return sent
            pos, vel = target_state(script, t)
            link.send(follow_target_message(int(t * 1e3), pos, vel))
            sent += 1
            next_t = (math.floor(t * rate_hz) + 1) / rate_hz
            time.sleep(max(0.0, (next_t - t) / time_scale))


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--to", default="udpout:127.0.0.1:14560")
    p.add_argument("--sysid", type=int, default=42)
    p.add_argument("--rate", type=float, default=20.0, help="messages per target s")
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--duration", type=float, default=60.0, help="target s")
    sub = p.add_subparsers(dest="shape", required=True)
    c = sub.add_parser("circle")
    c.add_argument("--center", type=float, nargs=3, default=(0.0, 0.0, 1.5))
    c.add_argument("--radius", type=float, default=0.6)
    c.add_argument("--speed", type=float, default=0.3)
    ln = sub.add_parser("line")
    ln.add_argument("--start", type=float, nargs=3, default=(-1.0, 0.0, 1.5))
    ln.add_argument("--end", type=float, nargs=3, default=(1.0, 0.0, 1.5))
    ln.add_argument("--speed", type=float, default=0.3)
    w = sub.add_parser("walk")
    w.add_argument("--center", type=float, nargs=3, default=(0.0, 0.0, 1.5))
    w.add_argument("--half-size", type=float, nargs=3, default=(1.0, 1.0, 0.3))
    w.add_argument("--speed", type=float, default=0.3)
    w.add_argument("--seed", type=int, default=0)
    return p


def script_from_args(a: argparse.Namespace) -> Script:
    """The motion the arguments describe."""
    if a.shape == "circle":
        return Script("circle", tuple(a.center), (a.radius, 0.0, 0.0), a.speed)
    if a.shape == "line":
        return Script("line", tuple(a.start), tuple(a.end), a.speed)
    return Script("walk", tuple(a.center), tuple(a.half_size), a.speed, a.seed)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; prints how many messages were sent."""
    a = _parser().parse_args(argv)
    for name in ("rate", "time_scale", "duration", "speed"):
        if not getattr(a, name) > 0:
            print(f"target_sim: --{name.replace('_', '-')} = {getattr(a, name)}: "
                  "expected > 0", file=sys.stderr)  # fmt: skip
            return 2
    try:
        sent = run(script_from_args(a), a.to, a.sysid, a.rate, a.time_scale,
                   a.duration)  # fmt: skip
    except KeyboardInterrupt:
        return 130
    print(f"target_sim: sent {sent} FOLLOW_TARGET")
    return 0


if __name__ == "__main__":
    sys.exit(main())
