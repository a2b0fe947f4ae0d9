"""Parameters: the controller's real gains read and written; refusals answered."""

import math
import struct

import pytest

from protocol.crtp.ports import Errno
from protocol.crtp.toc import decode_item_reply
from sitl.crtp.server import CrtpServer
from sitl.profile import load_profile
from sitl.vehicle import Vehicle


def ids(server) -> dict[str, int]:
    out = {}
    for ident in range(len(server.param.entries)):
        (reply,) = server.handle(b"\x2c\x02" + struct.pack("<H", ident), 0.0)
        out[decode_item_reply(reply[1:]).complete_name] = ident
    return out


def read(talk, ident: int, fmt: str):
    (reply,) = talk(2, 1, struct.pack("<H", ident))
    assert reply.payload[:3] == struct.pack("<HB", ident, 0)
    return struct.unpack(fmt, reply.payload[3:])[0]


def console(packets) -> str:
    return b"".join(p.payload for p in packets if p.port == 0).decode()


def test_gains_are_the_controllers_own(server, talk, vehicle):
    table = ids(server)
    c = vehicle.controller
    assert read(talk, table["pid_rate.roll_kp"], "<f") == c.roll_rate.kp == 250.0
    assert read(talk, table["pid_attitude.yaw_kd"], "<f") == pytest.approx(0.35)
    write = struct.pack("<Hf", table["pid_rate.pitch_kd"], 1.25)
    assert [p.payload for p in talk(2, 2, write)] == [write]  # echoed unchanged
    assert c.pitch_rate.kd == 1.25  # the emulator's PID changed at once
    assert read(talk, table["pid_rate.pitch_kd"], "<f") == 1.25


def test_a_non_finite_gain_is_refused_with_the_unchanged_value(server, talk, vehicle):
    ident = ids(server)["pid_attitude.roll_ki"]
    replies = talk(2, 2, struct.pack("<Hf", ident, math.nan))
    assert replies[0].channel == 2
    assert replies[0].payload == struct.pack("<Hf", ident, 3.0)  # what it still is
    assert "pid_attitude.roll_ki = nan" in console(replies)
    assert vehicle.controller.roll.ki == 3.0
    assert server.rejected == {"crtp_param_refused": 1}


def test_what_the_emulator_cannot_honour_is_refused(server, talk):
    table = ids(server)
    for name, value, ok in (("commander.enHighLevel", 1, False),
                            ("commander.enHighLevel", 0, True),
                            ("stabilizer.controller", 2, False),
                            ("stabilizer.estimator", 2, True),
                            ("stabilizer.estimator", 7, False),
                            ("stabilizer.stop", 1, False)):  # fmt: skip
        write = struct.pack("<HB", table[name], value)
        replies = talk(2, 2, write)
        got = replies[0].payload
        assert (got == write) is ok, (name, value)
        assert ("refused" in console(replies)) is not ok
    assert read(talk, table["commander.enHighLevel"], "<B") == 0
    assert read(talk, table["stabilizer.estimator"], "<B") == 2
    assert server.rejected == {"crtp_param_refused": 4}


def test_stop_switches_the_motors_when_crtp_is_the_only_face(vehicle):
    server = CrtpServer(vehicle, lambda now: vehicle, owns_motors=True)
    stop = ids(server)["stabilizer.stop"]
    server.handle(b"\x2e" + struct.pack("<HB", stop, 1), 0.0)
    assert not vehicle.motors_enabled
    server.handle(b"\x2e" + struct.pack("<HB", stop, 0), 0.0)
    assert vehicle.motors_enabled


def test_read_only_and_unknown_writes_are_dropped_and_counted(server, talk):
    table = ids(server)
    assert talk(2, 2, struct.pack("<HI", table["firmware.revision0"], 5)) == []
    assert talk(2, 2, struct.pack("<HI", 999, 5)) == []
    assert talk(2, 2, struct.pack("<H", table["pid_rate.roll_kp"]) + b"\x00") == []
    assert server.rejected == {
        "crtp_param_read_only": 1, "crtp_unknown_id": 1, "crtp_malformed": 1,
    }  # fmt: skip


def test_set_by_name(server, talk, vehicle):
    ident = ids(server)["pid_rate.yaw_kp"]
    names = b"pid_rate\0yaw_kp\0"
    ack, updated = talk(2, 3, b"\x00" + names + b"\x06" + struct.pack("<f", 99.0))
    assert ack.payload == b"\x00" + names + bytes([Errno.OK])
    assert updated.payload == struct.pack("<BHf", 1, ident, 99.0)
    assert vehicle.controller.yaw_rate.kp == 99.0
    (ack,) = talk(2, 3, b"\x00no\0such\0\x06" + bytes(4))
    assert ack.payload[-1] == Errno.ENOENT
    (ack,) = talk(2, 3, b"\x00firmware\0modified\0\x08\x00")
    assert ack.payload[-1] == Errno.EACCES
    replies = talk(2, 3, b"\x00commander\0enHighLevel\0\x08\x01")
    assert replies[0].payload[-1] == Errno.EINVAL and "refused" in console(replies)


def test_the_2014_profile_has_no_yaw_angle_gains():
    v = Vehicle(load_profile("cf1-2014"))
    names = {e.complete_name for e in CrtpServer(v, lambda now: v).param.entries}
    assert "pid_attitude.roll_kp" in names and "pid_attitude.yaw_kp" not in names
