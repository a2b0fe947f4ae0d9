"""The fixed payload layouts: setpoint, external position and pose, log data.

All little-endian (crtp.md §5-§7):

- legacy RPYT setpoint (3:0): ``<fffH`` roll deg, pitch deg (as the
  firmware receives it: cflib negates its user's pitch), yaw rate deg/s,
  thrust counts;
- external position (6:0): ``<fff`` x, y, z, m, world (z up);
- external pose (6:1, type 8): ``<Bfffffff`` type, x, y, z (m), qx, qy,
  qz, qw (world, z up);
- log data (5:2): block id u8, timestamp u24 (ms since boot, wrapping),
  the values in block order, no padding.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from protocol.crtp.errors import CrtpError
from protocol.crtp.ports import LocalizationType

RPYT = struct.Struct("<fffH")
EXT_POSITION = struct.Struct("<fff")
EXT_POSE = struct.Struct("<Bfffffff")
TIMESTAMP_MODULO = 1 << 24
"""Log timestamps are u24 ms: they wrap after about 4.66 h."""


@dataclass(frozen=True)
class Rpyt:
    """A legacy setpoint as on the wire (pitch: the firmware's, nose up > 0).

    Floats may be NaN or infinite here: the wire allows it; the receiver
    refuses them.
    """

    roll_deg: float
    pitch_deg: float
    yaw_rate_deg_s: float
    thrust: int


@dataclass(frozen=True)
class ExtPose:
    """An external position (``q_world_body`` None) or pose, world frame, m."""

    position_world: tuple[float, float, float]
    q_xyzw_world_body: tuple[float, float, float, float] | None = None


def _exact(what: str, payload: bytes, size: int) -> None:
    if len(payload) != size:
        raise CrtpError(
            "crtp_malformed", f"{what} of {len(payload)} bytes: expected {size}"
        )


def encode_rpyt(sp: Rpyt) -> bytes:
    """The 14-byte setpoint payload."""
    return RPYT.pack(sp.roll_deg, sp.pitch_deg, sp.yaw_rate_deg_s, sp.thrust)


def decode_rpyt(payload: bytes) -> Rpyt:
    """The setpoint of a 14-byte payload (floats unchecked).

    Raises:
        CrtpError: ``crtp_malformed`` for another length.
    """
    _exact("setpoint", payload, RPYT.size)
    return Rpyt(*RPYT.unpack(payload))


def encode_ext_position(position_world: tuple[float, float, float]) -> bytes:
    """The 12-byte external-position payload."""
    return EXT_POSITION.pack(*position_world)


def decode_ext_position(payload: bytes) -> ExtPose:
    """The position of a 12-byte payload (floats unchecked).

    Raises:
        CrtpError: ``crtp_malformed`` for another length.
    """
    _exact("external position", payload, EXT_POSITION.size)
    return ExtPose(EXT_POSITION.unpack(payload))


def encode_ext_pose(pose: ExtPose) -> bytes:
    """The 29-byte external-pose payload (type 8)."""
    q = pose.q_xyzw_world_body or (0.0, 0.0, 0.0, 1.0)
    return EXT_POSE.pack(LocalizationType.EXT_POSE, *pose.position_world, *q)


def decode_ext_pose(payload: bytes) -> ExtPose:
    """The pose of a 29-byte type-8 payload (floats unchecked).

    Raises:
        CrtpError: ``crtp_malformed`` for another length or type.
    """
    _exact("external pose", payload, EXT_POSE.size)
    kind, x, y, z, qx, qy, qz, qw = EXT_POSE.unpack(payload)
    if kind != LocalizationType.EXT_POSE:
        raise CrtpError("crtp_malformed", f"pose type {kind}: expected 8")
    return ExtPose((x, y, z), (qx, qy, qz, qw))


def encode_log_data(block_id: int, t_ms: int, values: bytes) -> bytes:
    """``[block id, ts u24 LE, values]``; ``t_ms`` wraps at 2^24."""
    ts = (t_ms % TIMESTAMP_MODULO).to_bytes(3, "little")
    return bytes([block_id]) + ts + values


def decode_log_header(payload: bytes) -> tuple[int, int, bytes]:
    """(block id, timestamp ms, value bytes) of a log-data payload.

    Raises:
        CrtpError: ``crtp_malformed`` when shorter than the 4-byte header.
    """
    if len(payload) < 4:
        raise CrtpError(
            "crtp_malformed", f"log data of {len(payload)} bytes: expected >= 4"
        )
    return payload[0], int.from_bytes(payload[1:4], "little"), payload[4:]
