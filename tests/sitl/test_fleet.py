"""Several vehicles in one emulator: contact is a crash, one link routes by id."""

import tempfile
import time

import pytest
from sitl_harness import DEFAULT_PROFILE, GCS_COMPID, GCS_SYSID

from offboard.demo.sitl_process import start_sitl, stop_sitl
from protocol.codec import Codec, Received
from protocol.enums import MavCmd, MavComponent, MavResult
from protocol.link import UdpLink
from protocol.messages import CommandAck, CommandLong, Heartbeat, StatusText
from protocol.modes import BaseMode
from sitl.cli import main
from sitl.fleet import Fleet, FleetConfig, FleetVehicle
from sitl.physics.contact import ContactMonitor, close_pairs
from sitl.physics.mocap import MocapConfig

pytestmark = pytest.mark.timeout(60)
ARM = MavCmd.COMPONENT_ARM_DISARM
GCS = Codec(GCS_SYSID, GCS_COMPID)


def _arm(target: int) -> CommandLong:
    return CommandLong(target_system=target, target_component=MavComponent.AUTOPILOT,
                       command=ARM, param1=1.0)  # fmt: skip


def test_close_pairs_against_brute_force_distances():
    """Pairs closer than the radius, each once, with their distance."""
    points = [(0, 0, 0), (0.1, 0, 0), (1, 1, 1), (1, 1.05, 1), (5, 5, 5)]
    got = close_pairs(points, 0.12)
    assert [(i, j) for i, j, _ in got] == [(0, 1), (2, 3)]
    assert got[0][2] == pytest.approx(0.1) and got[1][2] == pytest.approx(0.05)
    monitor = ContactMonitor([7, 8, 9, 10, 11], 0.12)
    assert [c.system_ids for c in monitor.check(1.0, points)] == [(7, 8), (9, 10)]
    assert monitor.check(1.1, points) == []  # each pair once


def _receive(links: list[UdpLink], seconds: float, fleet: Fleet) -> list[list]:
    got: list[list[Received]] = [[] for _ in links]
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        fleet.poll(0.0)
        for k, link in enumerate(links):
            got[k] += link.recv(0.005)
    return got


def test_mid_air_contact_crashes_both_and_spares_the_third():
    """Two armed vehicles flying into each other: both disarmed, motors cut, told.

    The fleet is stepped by hand (vehicle time, no wall clock) with real
    MAVLink over real UDP to three ground-station sockets.
    """
    clients = [UdpLink("udpin:127.0.0.1:0", GCS) for _ in range(3)]
    specs = tuple(
        FleetVehicle(k + 1, start, f"udpout:127.0.0.1:{c.local_address[1]}")
        for k, (start, c) in enumerate(
            zip([(0, 0, 0), (0.6, 0, 0), (3, 0, 0)], clients, strict=True)
        )
    )
    fleet = Fleet(FleetConfig(specs, contact_radius_m=0.15, mocap=MocapConfig()))
    try:
        fleet.advance(0.05)  # the vehicles speak first (udpout)
        _receive(clients, 0.2, fleet)
        for k, c in enumerate(clients):
            c.send(_arm(k + 1))
        got = _receive(clients, 0.3, fleet)
        for k in range(3):
            acks = [r.message for r in got[k] if isinstance(r.message, CommandAck)]
            assert [a.result for a in acks] == [MavResult.ACCEPTED], acks  # landed
        v1, v2, v3 = (m.vehicle for m in fleet.members)
        v1.set_state((0, 0, 1.0), (1.0, 0, 0))  # 0.6 m apart, closing at 2 m/s
        v2.set_state((0.6, 0, 1.0), (-1.0, 0, 0))
        v3.set_state((3, 0, 1.0))
        fleet.advance(fleet.t + 0.15)
        assert fleet.contacts.contacts == []
        assert v1.motors_enabled and v3.motors_enabled
        fleet.advance(fleet.t + 0.15)  # (0.6 - 0.15) / 2 = 0.225 s to contact
        [contact] = fleet.contacts.contacts
        assert contact.system_ids == (1, 2)
        assert 0.1 < contact.distance_m < 0.15
        assert v1.crashed and v2.crashed and not v3.crashed
        assert v1.motor_commands == v2.motor_commands == (0, 0, 0, 0)
        assert not v1.motors_enabled and not v2.motors_enabled and v3.motors_enabled
        fleet.advance(fleet.t + 1.1)  # a heartbeat later
        got = _receive(clients, 0.2, fleet)
        for k, other in ((0, 2), (1, 1)):
            texts = [
                r.message.text for r in got[k] if isinstance(r.message, StatusText)
            ]
            assert f"collision with vehicle {other} at" in " ".join(texts)
            beats = [r.message for r in got[k] if isinstance(r.message, Heartbeat)]
            assert beats and not beats[-1].base_mode & BaseMode.SAFETY_ARMED
        beats = [r.message for r in got[2] if isinstance(r.message, Heartbeat)]
        assert beats[-1].base_mode & BaseMode.SAFETY_ARMED  # the third flies on
        assert v1.position_world[2] < 0.5  # fell
    finally:
        fleet.close()
        for c in clients:
            c.close()


@pytest.mark.flight
def test_cli_fleet_on_one_link_routes_by_id_and_reports_ground_contact():
    """``sitl --vehicles 3 --one-link``: ids 1..3 on one socket; 1 and 2 touch.

    Vehicles 1 and 2 start 0.1 m apart (contact radius 0.15 m): both crash
    at once and refuse to arm; vehicle 3 arms, and only it answers a
    command addressed to system 3.
    """
    gcs = UdpLink("udpin:127.0.0.1:0", GCS)
    port = gcs.local_address[1]
    log = tempfile.TemporaryFile(mode="w+")
    process = start_sitl([f"udpout:127.0.0.1:{port}"],
                         [(0, 0, 0), (0.1, 0, 0), (2, 0, 0)], one_link=True,
                         profile=DEFAULT_PROFILE, speed=2.0, seed=None,
                         extra=["--contact-radius", "0.15"], stderr=log,
                         stdout=None)  # fmt: skip
    try:
        seen: list[Received] = []
        end = time.monotonic() + 10
        while time.monotonic() < end and len({r.src_system for r in seen}) < 3:
            seen += gcs.recv(0.05)
        assert {r.src_system for r in seen} == {1, 2, 3}
        for target in (2, 3):
            gcs.send(_arm(target))
        end = time.monotonic() + 3
        while time.monotonic() < end:
            seen += gcs.recv(0.05)
        acks = {r.src_system: r.message.result for r in seen
                if isinstance(r.message, CommandAck)}  # fmt: skip
        assert acks == {2: MavResult.DENIED, 3: MavResult.ACCEPTED}  # crashed; 1 silent
        texts = {(r.src_system, r.message.text) for r in seen
                 if isinstance(r.message, StatusText)}  # fmt: skip
        assert (1, "collision with vehicle 2 at 0.10 m: motors cut") in texts
        assert (2, "collision with vehicle 1 at 0.10 m: motors cut") in texts
    finally:
        stop_sitl(process)
        gcs.close()
        log.seek(0)
        stderr = log.read()
        log.close()
    assert "contact: vehicles 1 and 2 at 0.100 m: both crashed" in stderr


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--start", "0", "0", "0"], "--start has 3 numbers: expected X Y Z for each"),
        (["--start", *"0 0 0 1 0 0".split(), "--links", "udpout:127.0.0.1:1"],
         "--links has 1 values: expected one per vehicle (2)"),
        (["--start", *"0 0 0 1 0 0".split(), "--loss", "0.1"],
         "--loss: not supported with --vehicles 2"),
    ],
)  # fmt: skip
def test_fleet_cli_refuses_bad_input(argv, message, capsys):
    """Exit 2 with the option named; nothing silently ignored."""
    assert main(["--vehicles", "2", "--duration", "0", *argv]) == 2
    assert message in capsys.readouterr().err
