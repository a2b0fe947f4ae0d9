"""Motion capture in on its own socket, out to the Crazyflie as external position.

On the wire, in process: the emulator (``Sitl``, CRTP only, its mocap on
``mocap_out``) runs in a thread; the runner's `CrtpLink` dials it through
real cflib and a `MocapInput` reads the mocap ODOMETRY from its socket.
Every fix goes out as one CRTP packet 6:0 (header 0x6C, x y z float32 LE,
crtp.md section 7), the vehicle receives exactly those and fuses them.
The input's refusals are driven with real MAVLink frames over loopback.
"""

import math
import struct
import threading
import time

import numpy as np
import pytest
from cflib.crazyflie import Crazyflie
from ports import free_udp_port

from offboard.flight.link.crtp_link import CrtpLink
from offboard.flight.link.extpos_forward import ExtposForward
from offboard.flight.link.mocap_input import MocapInput
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_state import VehicleState
from offboard.flight.position_source import MOCAP_STREAM, PositionFixes, PositionSource
from protocol.codec import Codec
from protocol.crtp.packet_log import SENT, read_packet_log
from protocol.crtp.ports import LocalizationChannel, Port
from protocol.enums import EstimatorType, MavFrame
from protocol.link import UdpLink
from protocol.messages import Heartbeat, Odometry
from sitl.runner import Sitl, SitlConfig

START = (0.3, -0.2, 0.0)
DEADLINE_S = 15.0


def until(done, *steps) -> None:
    """Run ``steps`` until ``done()`` (a bounded wait: DEADLINE_S wall s)."""
    deadline = time.monotonic() + DEADLINE_S
    while not done():
        assert time.monotonic() < deadline, "timed out"
        for step in steps:
            step()


def test_every_mocap_fix_goes_to_the_vehicle_as_one_extpos_packet(tmp_path):
    crtp_port, mocap_port = free_udp_port(), free_udp_port()
    sitl = Sitl(SitlConfig(link="none", crtp=f"udp:127.0.0.1:{crtp_port}",
                           mocap_out=f"udpout:127.0.0.1:{mocap_port}",
                           start_world=START, seed=2, speed=4.0))  # fmt: skip
    stop = threading.Event()
    vehicle = threading.Thread(target=sitl.run, args=(stop,))
    crtplog = tmp_path / "f.crtplog"
    link = CrtpLink(f"udp://127.0.0.1:{crtp_port}", Rejections(), crtplog,
                    PositionFixes(PositionSource.AUTO))  # fmt: skip
    mocap = MocapInput(f"udpin:127.0.0.1:{mocap_port}", link.state, link.extpos)
    vehicle.start()
    try:
        link.open()
        until(lambda: link.connected_s is not None, lambda: link.receive(0.02))
        link.start_logs()
        until(lambda: mocap.fused >= 60, lambda: link.receive(0.02), mocap.receive)
    finally:
        mocap.close()
        link.close()
        time.sleep(0.1)  # the last packets reach the vehicle
        stop.set()
        vehicle.join(timeout=5)
    assert not vehicle.is_alive()
    packets = [p for p in read_packet_log(crtplog) if p.direction == SENT]
    extpos = [p for p in packets if p.port == Port.LOCALIZATION]
    assert extpos and {p.data[0] for p in extpos} == {0x6C}  # 6:0, cflib's link bits
    assert {p.channel for p in extpos} == {LocalizationChannel.EXT_POSITION}
    assert {len(p.payload) for p in extpos} == {12}
    sent = np.array([struct.unpack("<fff", p.payload) for p in extpos])
    assert len(sent) == mocap.forwarded == link.extpos.sent
    # the fixes flown on were sent, as float32, one packet each, in order
    fused = np.array([f.position_world for f in link.state.positions.history(
        MOCAP_STREAM)], dtype=np.float32)  # fmt: skip
    assert len(fused) >= 60
    first = int(np.flatnonzero((sent.astype(np.float32) == fused[0]).all(1))[0])
    np.testing.assert_array_equal(sent[first : first + len(fused)], fused)
    assert np.abs(sent - START).max() < 0.006  # the mocap's 1 mm noise, 6 sigma
    localization = sitl.crtp.server.localization  # the vehicle heard them all
    assert localization.received == len(sent) == sitl.estimate.external_fused
    assert localization.last.position_world == pytest.approx(tuple(sent[-1]))
    assert link.rejections.as_dict() == {}


def test_nothing_is_sent_before_cflib_is_connected():
    forward = ExtposForward(Crazyflie())
    assert forward((0.0, 0.0, 0.0)) is False
    assert forward((math.nan, 0.0, 0.0)) is False
    assert (forward.sent, forward.held) == (0, 1)


def odometry(t: float, pos_ned=(1.0, 2.0, -0.5), estimator=EstimatorType.MOCAP):
    return Odometry(time_usec=int(t * 1e6), frame_id=MavFrame.LOCAL_NED,
                    child_frame_id=MavFrame.BODY_FRD, pos_ned=pos_ned,
                    q_ned_frd=(math.nan,) * 4, estimator_type=estimator)  # fmt: skip


def test_only_believable_mocap_odometry_is_fused_and_forwarded():
    port = free_udp_port()
    state = VehicleState(None, Rejections(), PositionFixes(PositionSource.AUTO))
    for t in (9.98, 9.99, 10.0):
        state.clock.observe(t)
    forwarded: list[tuple[float, ...]] = []
    mocap = MocapInput(f"udpin:127.0.0.1:{port}", state,
                       lambda p: forwarded.append(tuple(p)) is None)  # fmt: skip
    bridge = UdpLink(f"udpout:127.0.0.1:{port}", Codec(1, 197))
    other = UdpLink(f"udpout:127.0.0.1:{port}", Codec(2, 197))
    try:
        bridge.send(odometry(10.0))  # taken: the first system heard
        bridge.send(Heartbeat(type=0, autopilot=0, base_mode=0, custom_mode=0,
                              system_status=0))  # fmt: skip
        bridge.send(odometry(10.01, estimator=EstimatorType.VIO))
        bridge.send(odometry(10.02, pos_ned=(math.nan, 0.0, 0.0)))
        bridge.send(odometry(10.03, pos_ned=(5000.0, 0.0, 0.0)))
        bridge.send(odometry(10.0))  # repeated
        other.send(odometry(10.04))
        bridge.send(odometry(10.05, pos_ned=(1.5, 2.0, -0.5)))
        bridge.send(odometry(30.0))  # forwarded, but 20 s off the vehicle clock
        until(lambda: len(forwarded) == 3 and mocap.fused == 2, mocap.receive)
        time.sleep(0.1)
        mocap.receive()
    finally:
        mocap.close()
        bridge.close()
        other.close()
    world = [(2.0, 1.0, 0.5), (2.0, 1.5, 0.5), (2.0, 1.0, 0.5)]  # NED -> world
    assert forwarded == [pytest.approx(p) for p in world]
    fixes = state.positions.history(MOCAP_STREAM)
    assert [f.t for f in fixes] == pytest.approx([10.0, 10.05])
    np.testing.assert_allclose(fixes[-1].position_world, world[1])
    assert state.rejections.as_dict() == {
        "not_mocap:HEARTBEAT": 1, "not_mocap:ODOMETRY": 1,
        "non_finite:ODOMETRY": 1, "out_of_range:ODOMETRY": 1,
        "old_fix:ODOMETRY": 1, "wrong_sysid:ODOMETRY": 1,
        "time_jump:ODOMETRY": 1,
    }  # fmt: skip
