"""The runner and the command line with CRTP, in-process over loopback UDP."""

import socket
import struct

import pytest
from ports import free_udp_port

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
