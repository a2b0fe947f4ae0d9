"""Port 6, LOCALIZATION: external position (6:0) and pose (6:1, type 8).

(crtp.md §7.) The firmware feeds them to its estimator (Kalman, with the
standard deviations of ``locSrv.extPosStdDev``/``extQuatStdDev``). Here
every accepted sample is **recorded** (`ExternalPosition`: the last one
and a count, readable by tests) and its position handed to ``fuse``: the
emulator passes `sitl.physics.estimate.StateEstimate.fuse_external`, so
the vehicle's own estimate (its ``stateEstimate`` log, and
LOCAL_POSITION_NED) is pulled toward it, as the Kalman filter fuses it.
The quaternion of a pose is recorded, not fused (the emulator's attitude
estimate is its own). A NaN or infinite coordinate is refused
(``crtp_position``) and never recorded nor fused; other lengths
(``crtp_malformed``) and the packed forms (6:1 type 9, 6:2), which cflib
0.1.34 does not send, are refused too.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket
from protocol.crtp.payloads import ExtPose, decode_ext_pose, decode_ext_position
from protocol.crtp.ports import LocalizationChannel, LocalizationType


@dataclass(frozen=True)
class ExternalPosition:
    """One accepted sample: vehicle time (s), position (world, m), quaternion.

    ``q_xyzw_world_body`` is None for a position-only sample.
    """

    t: float
    position_world: tuple[float, float, float]
    q_xyzw_world_body: tuple[float, float, float, float] | None


def _finite(pose: ExtPose) -> None:
    values = (*pose.position_world, *(pose.q_xyzw_world_body or ()))
    if not all(math.isfinite(v) for v in values):
        raise CrtpError(
            "crtp_position", f"external pose {values}: expected finite numbers"
        )


Fuse = Callable[[float, tuple[float, float, float]], None]
"""Takes an external position (vehicle s, world m) into the vehicle's estimate."""


class LocalizationService:
    """Records the external positions and poses a client sends; fuses them.

    Args:
        fuse: where each accepted position goes (the vehicle's estimate),
            or None to record only.
    """

    def __init__(self, fuse: Fuse | None = None) -> None:
        self.last: ExternalPosition | None = None
        self.received = 0
        self._fuse = fuse

    def handle(self, pk: CrtpPacket, now: float) -> list[CrtpPacket]:
        """Record (and fuse) one sample at vehicle time ``now`` (s); no reply.

        Raises:
            CrtpError: ``crtp_position``, ``crtp_malformed``, ``crtp_unsupported``.
        """
        p = pk.payload
        if pk.channel == LocalizationChannel.EXT_POSITION:
            pose = decode_ext_position(p)
        elif pk.channel == LocalizationChannel.GENERIC and p[:1] == bytes(
            [LocalizationType.EXT_POSE]
        ):
            pose = decode_ext_pose(p)
        else:
            kind = p[0] if p else None
            raise CrtpError(
                "crtp_unsupported",
                f"localization {pk.channel}:{kind}: only 6:0 and 6:1 type 8 are served",
            )
        _finite(pose)
        self.last = ExternalPosition(now, pose.position_world, pose.q_xyzw_world_body)
        self.received += 1
        if self._fuse is not None:
            self._fuse(now, pose.position_world)
        return []
