"""Log blocks: create, start, data on the period, the firmware's errno statuses."""

import math
import struct

import pytest

from protocol.crtp.payloads import decode_log_header
from protocol.crtp.ports import Errno
from protocol.crtp.toc import decode_item_reply
from sitl.crtp.log import LINK_TIMEOUT_S


def ids(server) -> dict[str, int]:
    out = {}
    for ident in range(len(server.log.entries)):
        (reply,) = server.handle(b"\x5c\x02" + struct.pack("<H", ident), 0.0)
        out[decode_item_reply(reply[1:]).complete_name] = ident
    return out


def ops(server, *names: str, type_byte: int = 0x77) -> bytes:
    table = ids(server)
    return b"".join(struct.pack("<BH", type_byte, table[n]) for n in names)


def control(talk, payload: bytes, now: float = 0.0) -> tuple[int, int, int]:
    (reply,) = talk(5, 1, payload, now)
    assert reply.port == 5 and reply.channel == 1 and len(reply.payload) == 3
    return tuple(reply.payload)


def test_a_block_streams_on_its_period_with_ms_timestamps(server, talk, vehicle):
    vehicle.set_state((1.0, -2.0, 0.5), velocity_world=(0.1, 0.2, 0.3))
    names = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z",
             "stateEstimate.vx", "stateEstimate.vy", "stateEstimate.vz")  # fmt: skip
    assert control(talk, b"\x06\x01" + ops(server, *names)) == (6, 1, Errno.OK)
    assert control(talk, b"\x03\x01\x01", now=1.0) == (3, 1, Errno.OK)  # 10 ms
    assert server.next_event() == pytest.approx(1.01)
    assert server.due(1.005, 0.0) == []
    (data,) = server.due(1.010, 0.0)
    assert len(data) == 29 and data[0] == 0x52  # 5:2, 6 floats
    block, ts, values = decode_log_header(data[1:])
    assert (block, ts) == (1, 1010)
    assert struct.unpack("<6f", values) == pytest.approx((1, -2, 0.5, 0.1, 0.2, 0.3))
    times = [decode_log_header(d[1:])[1] for t in range(1011, 2011)
             for d in server.due(t / 1000, 0.0)]  # fmt: skip
    assert len(times) == 100 and times[-1] == 2010  # 100 per second


def test_firmware_units_and_signs(server, talk, vehicle):
    half = 0.5 * 0.2  # 0.2 rad nose down (FLU pitch > 0): legacy pitch < 0
    vehicle.set_state((0, 0, 1), q_world_body=(math.cos(half), 0, math.sin(half), 0))
    names = ("stabilizer.roll", "stabilizer.pitch", "pm.vbat", "gyro.x")
    control(talk, b"\x06\x02" + ops(server, *names))
    control(talk, b"\x03\x02\x00")  # period 0: one sample
    (data,) = server.due(0.0, 0.0)
    roll, pitch, vbat, gyro_x = struct.unpack("<4f", decode_log_header(data[1:])[2])
    assert roll == pytest.approx(0.0, abs=1e-4)
    assert pitch == pytest.approx(-11.459, abs=1e-3)  # deg, legacy: nose up > 0
    assert vbat == pytest.approx(3.9, abs=1e-6) and gyro_x == 0.0
    assert server.due(1.0, 0.0) == []  # a single shot


def test_fetch_as_type_converts(server, talk, vehicle):
    vehicle.set_state((2.7, 0, 0))
    control(talk, b"\x06\x03" + ops(server, "stateEstimate.x", type_byte=0x71))
    control(talk, b"\x03\x03\x00")
    (data,) = server.due(0.0, 0.0)
    assert decode_log_header(data[1:])[2] == b"\x02"  # uint8 of 2.7


def test_errno_statuses_and_limits(server, talk):
    seven = ops(server, *[f"gyro.{a}" for a in "xyz"], *[f"acc.{a}" for a in "xyz"],
                "pm.vbat")  # fmt: skip
    assert control(talk, b"\x06\x01" + seven) == (6, 1, Errno.E2BIG)  # 28 > 26 bytes
    assert control(talk, b"\x03\x01\x01") == (3, 1, Errno.ENOENT)  # not created
    one = ops(server, "pm.vbat")
    assert control(talk, b"\x06\x01" + one) == (6, 1, Errno.OK)
    assert control(talk, b"\x06\x01" + one) == (6, 1, Errno.EEXIST)
    assert control(talk, b"\x07\x01" + one) == (7, 1, Errno.OK)  # append
    assert control(talk, b"\x07\x09" + one) == (7, 9, Errno.ENOENT)
    assert control(talk, b"\x06\x02\x77\xff\x7f") == (6, 2, Errno.ENOENT)
    assert control(talk, b"\x06\x02\x77\xff\xff") == (6, 2, Errno.ENOENT)  # raw address
    assert control(talk, b"\x04\x01") == (4, 1, Errno.OK)  # stop
    assert control(talk, b"\x02\x01") == (2, 1, Errno.OK)  # delete
    assert control(talk, b"\x02\x01") == (2, 1, Errno.ENOENT)
    assert control(talk, b"\x09\x01") == (9, 1, Errno.ENOEXEC)
    for k in range(16):
        assert control(talk, bytes([6, 20 + k]) + one) == (6, 20 + k, Errno.OK)
    assert control(talk, b"\x06\x50" + one) == (6, 0x50, Errno.ENOMEM)  # 17th block
    assert control(talk, b"\x05") == (5, 0, Errno.OK) and server.log.blocks == {}


def test_operations_limit_is_128_in_all(server, talk):
    one = ops(server, "pm.state", type_byte=0x44)  # int8: 26 fit one block
    for k in range(1, 6):  # 9 operations fit a packet: create, then append
        assert control(talk, bytes([6, k]) + one * 9)[2] == Errno.OK
        assert control(talk, bytes([7, k]) + one * 9)[2] == Errno.OK
        assert control(talk, bytes([7, k]) + one * (8 if k < 5 else 6))[2] == Errno.OK
    assert sum(len(b.ops) for b in server.log.blocks.values()) == 128
    assert control(talk, b"\x06\x06" + one)[2] == Errno.ENOMEM
    assert control(talk, b"\x07\x05" + one)[2] == Errno.ENOMEM


def test_blocks_are_dropped_when_the_link_falls_silent(server, talk):
    control(talk, b"\x06\x01" + ops(server, "pm.vbat"))
    control(talk, b"\x03\x01\x0a")
    assert server.due(0.1, LINK_TIMEOUT_S - 0.1)
    assert server.due(0.2, LINK_TIMEOUT_S + 0.1) == [] and server.log.blocks == {}
