"""External position and pose: recorded (no estimator to feed), NaN refused."""

import math
import struct

import pytest

from protocol.crtp.payloads import ExtPose, encode_ext_pose, encode_ext_position


def test_position_and_pose_are_recorded_as_sent(server):
    assert server.handle(b"\x6c" + encode_ext_position((1.0, 2.0, 0.5)), 3.0) == []
    last = server.localization.last
    assert (last.t, last.position_world, last.q_xyzw_world_body) == (
        3.0, (1.0, 2.0, 0.5), None,
    )  # fmt: skip
    pose = ExtPose((0.0, -1.0, 1.0), (0.0, 0.0, 0.0, 1.0))
    assert server.handle(b"\x6d" + encode_ext_pose(pose), 4.0) == []
    assert server.localization.last.q_xyzw_world_body == (0.0, 0.0, 0.0, 1.0)
    assert server.localization.received == 2 and server.rejected == {}


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_positions_are_never_recorded(server, bad):
    assert server.handle(b"\x6c" + struct.pack("<fff", 0.0, bad, 1.0), 0.0) == []
    pose = b"\x08" + struct.pack("<7f", 0, 0, 0, 0, 0, bad, 1)
    assert server.handle(b"\x6d" + pose, 0.0) == []
    assert server.localization.last is None
    assert server.rejected == {"crtp_position": 2}


def test_other_layouts_are_refused(server):
    server.handle(b"\x6c" + bytes(11), 0.0)  # short
    server.handle(b"\x6d\x09" + bytes(10), 0.0)  # packed pose: not sent by cflib
    server.handle(b"\x6e" + bytes(8), 0.0)  # packed position
    assert server.rejected == {"crtp_malformed": 1, "crtp_unsupported": 2}
