"""A Crazyflie's log blocks as the vehicle's state: clock, attitude, fixes, landed.

Over CRTP the runner logs two blocks at 100 Hz (`LOG_BLOCKS`, cflib
``LogConfig`` objects started by `offboard.flight.link.crtp_link`):

- ``estimate``: ``stateEstimate.x/.y/.z/.vx/.vy/.vz`` (m, m/s, world z up):
  the vehicle's own estimate, the position source over CRTP (its stream
  `ESTIMATE_STREAM`, a ``--position vehicle`` source);
- ``attitude``: ``stabilizer.roll/.pitch/.yaw`` (deg; roll + right side
  down, pitch the firmware's legacy sign, + nose up, yaw + counter-clockwise
  seen from above), ``stabilizer.thrust`` (the controller's thrust, counts)
  and ``pm.vbat`` (V).

`CrtpTelemetry.accept` takes one sample (cflib's ``data_received_cb``
arguments, handed over by the link on the tick thread) into the
`VehicleState`: the vehicle clock from the log timestamps (u24 ms since
boot, unwrapped), yaw and ``q_ned_frd``, position and velocity, a
`PositionFix` per estimate sample, and what the MAVLink heartbeat and
EXTENDED_SYS_STATE would say: ``armed`` = the motors run (thrust > 0), and
``landed`` (a Crazyflie reports neither), inferred: motors off and at rest,
or within `LANDED_HEIGHT_M` of the ground and not moving vertically; the
ground is where the vehicle last rested with its motors off (0 until then,
the flight plan's assumption for a start in the air).

Refused as over MAVLink (`offboard.flight.link.vehicle_state`), counted in
``rejections`` and changing nothing: non-finite values, positions or
velocities out of range, stamps far from the newest one, a fix not newer
than the last.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np

from offboard.flight.link.vehicle_state import (
    MAX_CLOCK_RATE,
    MAX_POSITION_M,
    MAX_SPEED_M_S,
    MAX_STAMP_JUMP_S,
    VehicleState,
)
from offboard.flight.position_source import PositionFix
from protocol.crtp.payloads import TIMESTAMP_MODULO
from protocol.frames import q_ned_frd_from_q_world_flu
from protocol.quaternion import q_from_euler_zyx

ESTIMATE_BLOCK = "estimate"
ATTITUDE_BLOCK = "attitude"
LOG_BLOCKS: dict[str, tuple[str, ...]] = {
    ESTIMATE_BLOCK: tuple(
        f"stateEstimate.{a}" for a in ("x", "y", "z", "vx", "vy", "vz")
    ),
    ATTITUDE_BLOCK: ("stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw",
                     "stabilizer.thrust", "pm.vbat"),
}  # fmt: skip
"""The log blocks, by name: their variables (floats, at most 26 bytes each)."""
LOG_PERIOD_MS = 10
"""Both blocks at 100 Hz of vehicle time."""
ESTIMATE_STREAM = "CRTP/stateEstimate"
"""The position stream of the Crazyflie's own estimate (a vehicle source)."""
LANDED_HEIGHT_M = 0.03
"""On the ground: within this height of it, m ..."""
LANDED_SPEED_M_S = 0.1
"""... and moving up or down slower than this, m/s."""
REST_SPEED_M_S = 0.2
"""Motors off and slower than this, m/s: resting (the ground is here)."""


class LogClock:
    """Log timestamps (u24 ms since boot, wrapping after 4.66 h) as seconds."""

    def __init__(self) -> None:
        self._wraps = 0
        self._last: int | None = None

    def seconds(self, ts_ms: int) -> float:
        """Vehicle s since boot of ``ts_ms``, unwrapped against the last one `advance`d.

        Nothing is remembered: a stamp must be believed before it counts
        (a single forged stamp 2.3 h off would otherwise count a wrap and
        put every true stamp after it 4.66 h in the future).
        """
        ts = int(ts_ms) % TIMESTAMP_MODULO
        return (ts + self._wraps_at(ts) * TIMESTAMP_MODULO) * 1e-3

    def advance(self, ts_ms: int) -> None:
        """Take ``ts_ms`` (a believed stamp) as the last one: a wrap is counted."""
        ts = int(ts_ms) % TIMESTAMP_MODULO
        self._wraps = self._wraps_at(ts)
        self._last = ts

    def _wraps_at(self, ts: int) -> int:
        if self._last is not None and ts < self._last - TIMESTAMP_MODULO // 2:
            return self._wraps + 1
        return self._wraps


class CrtpTelemetry:
    """Log samples into one `VehicleState` (see the module docstring).

    Args:
        state: the vehicle's state (its clock, positions and rejections).
        wall: the wall clock, s (tests pass their own).

    Attributes:
        thrust: ``stabilizer.thrust`` last heard, counts (None before).
        ground_z: where the vehicle last rested with its motors off, m.
        samples: accepted samples per block.
    """

    def __init__(self, state: VehicleState, wall: Callable[[], float] = time.monotonic):
        self.state = state
        self._wall = wall
        self._log_clock = LogClock()
        self._newest: tuple[float, float] | None = None  # (wall s, vehicle s)
        self.thrust: float | None = None
        self.ground_z: float | None = None
        self.samples: dict[str, int] = dict.fromkeys(LOG_BLOCKS, 0)

    def accept(self, block: str, ts_ms: int, data: Mapping[str, float]) -> bool:
        """Take one sample of ``block``; False (counted) when refused."""
        names = LOG_BLOCKS.get(block)
        if names is None:
            return self._reject("unknown_block", block, f"block {block!r}")
        values = [data.get(n, math.nan) for n in names]
        if not all(isinstance(v, float | int) and math.isfinite(v) for v in values):
            return self._reject("non_finite", block, f"values {values}")
        t = self._log_clock.seconds(ts_ms)
        if not self._believable(block, t):
            return False
        self._log_clock.advance(ts_ms)
        handled = (
            self._estimate(t, values)
            if block == ESTIMATE_BLOCK
            else self._attitude(t, values)
        )
        if handled:
            self.samples[block] += 1
        return handled

    def _reject(self, kind: str, block: str, detail: str) -> bool:
        self.state.rejections.reject(f"{kind}:{block}", detail)
        return False

    def _believable(self, block: str, t: float) -> bool:
        """A stamp near the newest one (as `VehicleState` judges MAVLink's)."""
        wall = self._wall()
        if self._newest is not None:
            elapsed = max(0.0, wall - self._newest[0])
            ahead = MAX_STAMP_JUMP_S + MAX_CLOCK_RATE * elapsed
            if not self._newest[1] - MAX_STAMP_JUMP_S <= t <= self._newest[1] + ahead:
                why = f"stamp {t:.3f} s, newest {self._newest[1]:.3f} s"
                return self._reject("time_jump", block, why)
        if self._newest is None or t >= self._newest[1]:
            self._newest = (wall, t)
        return True

    def _stamp(self, t: float) -> None:
        state = self.state
        state.clock.observe(t)
        state.last_telemetry_t = max(t, state.last_telemetry_t or t)

    def _estimate(self, t: float, values: list[float]) -> bool:
        pos, vel = np.array(values[:3], float), np.array(values[3:], float)
        if np.abs(pos).max() > MAX_POSITION_M or np.abs(vel).max() > MAX_SPEED_M_S:
            why = f"pos {pos.tolist()} vel {vel.tolist()}"
            return self._reject("out_of_range", ESTIMATE_BLOCK, why)
        self._stamp(t)
        state = self.state
        state.position_world, state.velocity_world = pos, vel
        received = state.clock.now()
        if not state.positions.offer(PositionFix(t, pos, ESTIMATE_STREAM, received)):
            self._reject("old_fix", ESTIMATE_BLOCK, f"stamp {t:.3f} s")
        self._update_landed()
        return True

    def _attitude(self, t: float, values: list[float]) -> bool:
        roll, pitch_legacy, yaw, thrust, vbat = values
        self._stamp(t)
        state = self.state
        yaw_world = math.radians(yaw)
        q_world = q_from_euler_zyx(math.radians(roll), -math.radians(pitch_legacy),
                                   yaw_world)  # fmt: skip
        state.yaw_world = math.atan2(math.sin(yaw_world), math.cos(yaw_world))
        state.q_ned_frd = q_ned_frd_from_q_world_flu(q_world)
        self.thrust, state.battery_v, state.battery_t = thrust, vbat, t
        state.armed = thrust > 0
        self._update_landed()
        return True

    def _update_landed(self) -> None:
        """``landed`` from the motors and the estimate (module docstring)."""
        state = self.state
        pos, vel = state.position_world, state.velocity_world
        if pos is None or vel is None or self.thrust is None:
            return
        if self.thrust <= 0 and float(np.linalg.norm(vel)) < REST_SPEED_M_S:
            self.ground_z = float(pos[2])
            state.landed = True
            return
        ground = self.ground_z if self.ground_z is not None else 0.0
        low = float(pos[2]) - ground < LANDED_HEIGHT_M
        state.landed = low and abs(float(vel[2])) < LANDED_SPEED_M_S
