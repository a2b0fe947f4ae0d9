"""External position and pose: recorded and fused into the estimate, NaN refused."""

import math
import struct

import pytest

from protocol.crtp.payloads import ExtPose, encode_ext_pose, encode_ext_position
from sitl.crtp.server import CrtpServer
from sitl.physics.estimate import EXTPOS_GAIN, EstimateConfig, StateEstimate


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


@pytest.mark.parametrize("latency_s", [0.0, 0.05])
def test_external_positions_pull_the_vehicles_estimate_toward_them(vehicle, latency_s):
    """A Kalman filter trusting extpos: the estimate follows what it is told.

    The vehicle rests at the origin; a client keeps saying it is 0.2 m east
    and 0.5 m up. After n samples the estimate has moved the closed-form
    fraction 1 - (1 - g)^n of the way; the truth is untouched, and the
    estimate keeps its offset when the samples stop.
    """
    estimate = StateEstimate(EstimateConfig(latency_s=latency_s))
    estimate.observe(0.0, vehicle.position_world, vehicle.velocity_world)
    server = CrtpServer(vehicle, estimate.at, fuse=estimate.fuse_external)
    told = (0.2, 0.0, 0.5)
    for k in range(1, 31):
        assert server.handle(b"\x6c" + encode_ext_position(told), 0.01 * k) == []
        estimate.observe(0.01 * k, vehicle.position_world, vehicle.velocity_world)
        if k == 5:
            fraction = 1 - (1 - EXTPOS_GAIN) ** 5
            assert estimate.at(0.05).position_world == pytest.approx(
                tuple(fraction * c for c in told), abs=1e-6
            )
    assert estimate.external_fused == 30 and server.localization.received == 30
    assert estimate.at(0.3).position_world == pytest.approx(told, abs=2e-3)
    assert estimate.at(5.0).position_world == pytest.approx(told, abs=2e-3)  # kept
    assert vehicle.position_world == pytest.approx((0.0, 0.0, 0.0))


def test_refused_external_positions_are_not_fused(vehicle):
    estimate = StateEstimate()
    estimate.observe(0.0, vehicle.position_world, vehicle.velocity_world)
    server = CrtpServer(vehicle, estimate.at, fuse=estimate.fuse_external)
    server.handle(b"\x6c" + struct.pack("<fff", 1.0, math.nan, 1.0), 0.0)
    server.handle(b"\x6c" + bytes(11), 0.0)
    assert estimate.external_fused == 0
    assert estimate.at(0.0).position_world == pytest.approx((0.0, 0.0, 0.0))
