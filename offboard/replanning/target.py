"""A moving target from MAVLink FOLLOW_TARGET (#144), in a local frame.

FOLLOW_TARGET carries a *global* position (lat/lon in degE7, alt AMSL).
A motion-capture room has no GNSS, so this project uses the message's
position fields in a **documented local convention** (both
`tools/target_sim.py` and the runner follow it):

- the wire integers ``lat`` and ``lon`` are the target's local NED north
  and east in **millimetres** (int32: +-2147 km at 1 mm); in the typed
  message (`protocol.messages.FollowTarget`, degrees = raw * 1e-7) that
  is ``north_m = lat_deg * 1e4``, ``east_m = lon_deg * 1e4``;
- ``alt`` is the local height **up**, m (world z);
- ``vel`` is the local NED velocity, m/s (the spec's own frame for it);
- ``est_capabilities`` bit 0 (position) must be set; without bit 1 the
  velocity is taken as zero;
- ``timestamp`` is the sender's clock and is not used: the target's time
  is when the runner received it, on the vehicle clock.

The NED north/east/down origin is the world origin (`protocol.frames`:
world x East, y North, z Up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.frames import ned_from_world, world_from_ned
from protocol.link import Received
from protocol.messages import FollowTarget

M_PER_DEG = 1e4
"""Local metres per FOLLOW_TARGET degree (wire integer = mm)."""
CAP_POSITION, CAP_VELOCITY = 1, 2
STALE_S = 1.0
"""A target older than this is predicted no further (held where it was)."""


@dataclass(frozen=True)
class TargetState:
    """Where the target was at vehicle time ``t`` (world frame, SI)."""

    t: float
    position_world: np.ndarray
    velocity_world: np.ndarray

    def predicted(self, t: float, now: float | None = None) -> tuple[np.ndarray, ...]:
        """(position m, velocity m/s) at ``t`` at constant velocity.

        A target whose message is older than ``STALE_S`` at ``now``
        (default: ``t``) is held where it was last heard, at rest.
        """
        age = (t if now is None else now) - self.t
        if age > STALE_S:
            return self.position_world.copy(), np.zeros(3)
        tau = max(t - self.t, 0.0)
        return self.position_world + self.velocity_world * tau, (
            self.velocity_world.copy()
        )


def follow_target_message(
    timestamp_ms: int, position_world: np.ndarray, velocity_world: np.ndarray
) -> FollowTarget:
    """The FOLLOW_TARGET for a target at ``position_world`` (m), ``velocity_world``."""
    north, east, down = ned_from_world(np.asarray(position_world, float))
    vel_ned = ned_from_world(np.asarray(velocity_world, float))
    return FollowTarget(
        timestamp=int(timestamp_ms),
        est_capabilities=CAP_POSITION | CAP_VELOCITY,
        lat_deg=round(float(north) * 1e3) * 1e-7,
        lon_deg=round(float(east) * 1e3) * 1e-7,
        alt=float(-down),
        vel=tuple(float(c) for c in vel_ned),
    )


def target_from_message(msg: FollowTarget, t: float) -> TargetState | None:
    """The target a FOLLOW_TARGET describes, received at vehicle time ``t``.

    None when the message has no position (capability bit 0 clear) or a
    non-finite field.
    """
    if not msg.est_capabilities & CAP_POSITION:
        return None
    ned = np.array([msg.lat_deg * M_PER_DEG, msg.lon_deg * M_PER_DEG, -msg.alt])
    vel_ned = np.asarray(msg.vel, float)
    if not msg.est_capabilities & CAP_VELOCITY:
        vel_ned = np.zeros(3)
    if not (np.all(np.isfinite(ned)) and np.all(np.isfinite(vel_ned))):
        return None
    return TargetState(t, world_from_ned(ned), world_from_ned(vel_ned))


class TargetSource:
    """The newest target heard from one system id.

    Args:
        system_id: the target's MAVLink system id.
    """

    def __init__(self, system_id: int):
        self.system_id = system_id
        self.latest: TargetState | None = None
        self.received = 0
        self.ignored = 0

    def accept(self, rx: Received, t: float) -> None:
        """Take a received message at vehicle time ``t`` (others are ignored)."""
        if not isinstance(rx.message, FollowTarget):
            return
        state = None
        if rx.src_system == self.system_id:
            state = target_from_message(rx.message, t)
        if state is None:
            self.ignored += 1
            return
        self.latest = state
        self.received += 1
