"""A fixed flight of the emulator core, sampled: the `--ideal` regression trace.

`trace(name)` flies profile ``name`` through a seeded sequence of legacy
setpoints (thrust steps, zero-thrust blips, roll/pitch steps, yaw rates) for
4 s of vehicle time and returns the state every 50 ms. The golden file
``tests/sitl/data/ideal_trace.json`` was written by this module against the emulator
before the realism effects existed (commit 4f9c379), so the test that compares
them proves ``--ideal`` is that vehicle, tick for tick. Run as a script to
print the JSON: ``python tests/support/sitl_ideal_trace.py``.
"""

from __future__ import annotations

import json
import random
import sys

from sitl.firmware.commander import LegacySetpoint
from sitl.profile import load_profile
from sitl.vehicle import Vehicle

SECONDS = 4.0


def setpoints(seed: int) -> list[LegacySetpoint]:
    """One setpoint per 10 ms: hover-ish thrust with steps, blips and tilts."""
    rng = random.Random(seed)
    out = [LegacySetpoint(0.0, 0.0, 0.0, 0)]
    roll = pitch = yaw = 0.0
    thrust = 0
    for k in range(1, round(SECONDS * 100)):
        if k % 25 == 0:
            roll, pitch = rng.uniform(-8, 8), rng.uniform(-8, 8)
            yaw = rng.uniform(-60, 60)
            thrust = rng.randrange(38000, 56000)
        if k % 97 == 0:
            thrust_now = 0
        else:
            thrust_now = thrust if k > 20 else 0
        out.append(LegacySetpoint(roll, pitch, yaw, thrust_now))
    return out


def trace(name: str, vehicle: Vehicle | None = None) -> list[list[float]]:
    """Position, quaternion, body rate and motor commands every 50 ms."""
    v = vehicle or Vehicle(load_profile(name), (0.0, 0.0, 0.0), seed=1)
    rows = []
    for k, sp in enumerate(setpoints(7)):
        v.set_setpoint(sp)
        v.step(10)
        if k % 5 == 4:
            rows.append([*v.position_world, *v.q_world_body, *v.omega_body,
                         *map(float, v.motor_commands)])  # fmt: skip
    return rows


if __name__ == "__main__":
    json.dump({n: trace(n) for n in ("cf1-2014", "cf21")}, sys.stdout)
