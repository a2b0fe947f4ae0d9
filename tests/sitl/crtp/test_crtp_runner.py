"""The runner and the command line with CRTP, in-process over loopback UDP."""

import socket
import struct

import numpy as np
import pytest
from ports import free_udp_port

from protocol.codec import Codec
from protocol.enums import EstimatorType, MavComponent
from protocol.link import UdpLink
from protocol.messages import Odometry
from sitl.cli import build_parser, config_from_args, with_crtp
from sitl.fleet import Fleet
from sitl.fleet_cli import fleet_config_from_args
from sitl.runner import Sitl, SitlConfig


def client(port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.settimeout(1.0)
    s.connect(("127.0.0.1", port))
    return s


def test_command_line():
    a = build_parser().parse_args(["--link", "none", "--crtp", "udp://127.0.0.1:19850"])
    assert config_from_args(a).crtp == "udp://127.0.0.1:19850"
    a = build_parser().parse_args(["--link", "none"])
    with pytest.raises(ValueError, match="--link none: expected --crtp"):
        config_from_args(a)
    fleet = ["--vehicles", "2", "--start", "0", "0", "0", "1", "0", "0"]
    a = build_parser().parse_args([*fleet, "--crtp", "udp:127.0.0.1:19850"])
    assert with_crtp(fleet_config_from_args(a), a).crtp == "udp:127.0.0.1:19850"


def test_crtp_only_vehicle_answers_logs_and_flies():
    port = free_udp_port()
    sitl = Sitl(SitlConfig(link="none", crtp=f"udp:127.0.0.1:{port}"))
    c = client(port)
    try:
        assert sitl.vehicle.motors_enabled  # a CF2 auto-arms: no PX4 layer
        c.send(b"\xfd\x00")
        sitl.receive(0.2)
        assert c.recv(64).startswith(b"\xf1Bitcraze Crazyflie")
        c.send(b"\x5d\x06\x01\x77\x06\x00")  # log block 1: stateEstimate.z (id 6)
        c.send(b"\x5d\x03\x01\x01")  # every 10 ms
        c.send(b"\x3c" + struct.pack("<fffH", 0, 0, 0, 0))  # unlock
        sitl.receive(0.2)
        assert c.recv(64) == b"\x51\x06\x01\x00" and c.recv(64) == b"\x51\x03\x01\x00"
        for _ in range(50):
            c.send(b"\x3c" + struct.pack("<fffH", 0, 0, 0, 45000))
            sitl.receive(0.0)
            sitl.advance(sitl.vehicle.t + 0.01)
        data = [c.recv(64) for _ in range(50)]
        assert all(d[:2] == b"\x52\x01" and len(d) == 9 for d in data)
        assert struct.unpack("<f", data[-1][5:])[0] > 0.05  # climbing
        assert "crtp on udp:127.0.0.1" in sitl.crtp.report()
    finally:
        c.close()
        sitl.close()


def test_next_to_mavlink_and_in_a_fleet_each_vehicle_has_its_port():
    base = free_udp_port()
    mav = free_udp_port()
    a = build_parser().parse_args([
        "--vehicles", "2", "--start", "0", "0", "0", "1", "0", "0",
        "--link", f"udpin:127.0.0.1:{mav}", "--crtp", f"udp:127.0.0.1:{base}",
    ])  # fmt: skip
    fleet = Fleet(with_crtp(fleet_config_from_args(a), a))
    clients = []
    try:
        ports = [m.crtp.transport.url.port for m in fleet.members]
        assert ports == [base, base + 1]
        clients = [client(p) for p in ports]
        for c in clients:
            c.send(b"\xdd\x00")
        fleet.poll(0.2)
        assert [c.recv(64) for c in clients] == [b"\xd1\x00\x0c\x00\x00\x00"] * 2
        assert not fleet.members[0].vehicle.motors_enabled  # MAVLink arming owns them
    finally:
        for c in clients:
            c.close()
        fleet.close()


def test_mocap_out_command_line():
    base = ["--link", "none", "--crtp", "udp:127.0.0.1:19850"]
    a = build_parser().parse_args([*base, "--mocap-out", "udpout:127.0.0.1:14550"])
    assert config_from_args(a).mocap_out == "udpout:127.0.0.1:14550"
    for bad, match in [
        (["--mocap-out", "udpin:0.0.0.0:14550"], "expected udpout:HOST:PORT"),
        (["--mocap-out", "udpout:127.0.0.1:14550", "--no-mocap"], "one of them"),
    ]:
        with pytest.raises(ValueError, match=match):
            config_from_args(build_parser().parse_args([*base, *bad]))


def test_mocap_out_streams_only_the_mocap_odometry_at_its_rate():
    """A CRTP-only vehicle in a mocap lab: the mocap on a socket of its own.

    Every frame is ODOMETRY with estimator type MOCAP from the mocap
    component (nothing else: no heartbeat, no telemetry), one per 10 ms of
    vehicle time, the position the truth's within the mocap's noise.
    """
    mocap_port, crtp_port = free_udp_port(), free_udp_port()
    listener = UdpLink(f"udpin:127.0.0.1:{mocap_port}", Codec(255, 190))
    sitl = Sitl(SitlConfig(link="none", crtp=f"udp:127.0.0.1:{crtp_port}",
                           mocap_out=f"udpout:127.0.0.1:{mocap_port}",
                           start_world=(-1.0, 0.5, 0.0), seed=3))  # fmt: skip
    try:
        sitl.advance(0.5)
        got = listener.recv(0.5)
        while more := listener.recv(0.05):
            got += more
    finally:
        sitl.close()
        listener.close()
    assert {type(rx.message) for rx in got} == {Odometry}
    assert {rx.src_component for rx in got} == {MavComponent.VISUAL_INERTIAL_ODOMETRY}
    assert {rx.message.estimator_type for rx in got} == {EstimatorType.MOCAP}
    t = [rx.message.time_usec * 1e-6 for rx in got]
    assert len(t) == pytest.approx(50, abs=2)
    assert np.diff(t) == pytest.approx(0.01, abs=1.5e-3)  # vehicle ms ticks
    pos_ned = np.array([rx.message.pos_ned for rx in got])
    assert np.abs(pos_ned - (0.5, -1.0, 0.0)).max() < 0.01  # NED of (-1, 0.5, 0)


def test_external_positions_over_crtp_reach_the_state_estimate_log():
    """External positions on the wire move the stateEstimate log (fused)."""
    port = free_udp_port()
    sitl = Sitl(SitlConfig(link="none", crtp=f"udp:127.0.0.1:{port}", seed=1))
    c = client(port)
    try:
        c.send(b"\x5d\x06\x01\x77\x04\x00")  # log block 1: stateEstimate.x (id 4)
        c.send(b"\x5d\x03\x01\x01")  # every 10 ms
        sitl.receive(0.2)
        assert c.recv(64) == b"\x51\x06\x01\x00" and c.recv(64) == b"\x51\x03\x01\x00"
        for _ in range(40):
            c.send(b"\x6c" + struct.pack("<fff", 0.3, 0.0, 0.0))  # send_extpos
            sitl.receive(0.05)
            sitl.advance(sitl.vehicle.t + 0.01)
        data = [c.recv(64) for _ in range(40)]
    finally:
        c.close()
        sitl.close()
    x = [struct.unpack("<f", d[5:9])[0] for d in data if d[:2] == b"\x52\x01"]
    assert x[0] < 0.1 and x[-1] == pytest.approx(0.3, abs=0.005)
    assert sitl.vehicle.position_world[0] == pytest.approx(0.0, abs=1e-6)
    assert sitl.estimate.external_fused == 40
