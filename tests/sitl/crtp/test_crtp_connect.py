"""The connect sequence cflib 0.1.34 runs (crtp.md §3), byte for byte, in-process."""

import struct

from protocol.crtp.packet import CrtpPacket, decode_packet
from protocol.crtp.ports import Port
from protocol.crtp.toc import decode_item_reply
from protocol.crtp.types import LOG_TYPES, PARAM_EXTENDED, PARAM_READ_ONLY, param_type


def test_link_source_protocol_version_log_reset_and_memory_count(server):
    # 1: link source -> the magic string, 30 bytes
    (reply,) = server.handle(b"\xfd\x00", 0.0)
    assert reply[0] == 0xF1 and reply[1:] == b"Bitcraze Crazyflie".ljust(30, b"\0")
    # 2: protocol version 12
    assert server.handle(b"\xdd\x00", 0.0) == [b"\xd1\x00\x0c\x00\x00\x00"]
    # 3: log reset: [cmd, id, status], 3 bytes
    assert server.handle(b"\x5d\x05", 0.0) == [b"\x51\x05\x00\x00"]
    # 6: no memories
    assert server.handle(b"\x4c\x01", 0.0) == [b"\x40\x01\x00"]
    # 9: the latency ping is echoed as sent, header and all
    ping = b"\xfc\x00" + struct.pack("<d", 12.5)
    assert server.handle(ping, 0.0) == [ping]
    # null packets and the sink: nothing
    assert server.handle(b"\xf3", 0.0) == server.handle(b"\xfe\x01", 0.0) == []


def _toc(server, header: int) -> tuple[int, int, list]:
    (info,) = server.handle(bytes([header, 3]), 0.0)
    cmd, n, crc = struct.unpack_from("<BHI", info, 1)
    assert cmd == 3
    items = []
    for ident in range(n):
        (reply,) = server.handle(bytes([header, 2]) + struct.pack("<H", ident), 0.0)
        assert len(reply) <= 31
        items.append(decode_item_reply(decode_packet(reply).payload))
    return n, crc, items


def test_log_and_param_tocs_decode_as_cflib_reads_them_with_distinct_crcs(server):
    n_log, crc_log, log_items = _toc(server, 0x5C)
    n_par, crc_par, par_items = _toc(server, 0x2C)
    assert crc_log != crc_par  # cflib's cache keys on the CRC alone
    assert [e.ident for e in log_items] == list(range(n_log))
    assert all(e.type_byte in LOG_TYPES for e in log_items)
    names = {e.complete_name for e in log_items}
    for name in ("stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw",
                 "stabilizer.thrust", "stateEstimate.x", "stateEstimate.vz",
                 "pm.vbat", "gyro.x", "gyro.z", "acc.x", "acc.z"):  # fmt: skip
        assert name in names
    (info,) = server.handle(b"\x5c\x03", 0.0)
    assert info[8:] == bytes([16, 128])  # max blocks, max operations
    assert n_par >= 1
    params = {e.complete_name: e for e in par_items}
    for name in ("pid_rate.roll_kp", "pid_rate.yaw_kd", "pid_attitude.pitch_ki",
                 "stabilizer.estimator", "stabilizer.controller",
                 "stabilizer.stop", "commander.enHighLevel"):  # fmt: skip
        assert not params[name].type_byte & (PARAM_EXTENDED | PARAM_READ_ONLY)
    assert params["firmware.revision0"].type_byte & PARAM_READ_ONLY


def test_every_param_reads_back_exactly_its_size(server):
    n, _, items = _toc(server, 0x2C)
    for e in items:
        (reply,) = server.handle(b"\x2d" + struct.pack("<H", e.ident), 0.0)
        pk = decode_packet(reply)
        assert pk.port == Port.PARAM and pk.channel == 1
        assert pk.payload[:3] == struct.pack("<HB", e.ident, 0)
        assert len(pk.payload[3:]) == param_type(e.type_byte).size, e
    (reply,) = server.handle(b"\x2d" + struct.pack("<H", n), 0.0)
    assert decode_packet(reply).payload == struct.pack("<HB", n, 2)  # ENOENT


def test_unknown_toc_ids_and_requests_are_counted_not_answered(server):
    assert server.handle(b"\x5c\x02\xff\x7f", 0.0) == []
    assert server.handle(b"\x2c\x01", 0.0) == []  # TOC v1: gone from the firmware
    assert server.rejected == {"crtp_unknown_id": 1, "crtp_malformed": 1}


def test_platform_queries_and_commands(talk):
    (fw,) = talk(13, 1, b"\x01")
    assert fw.payload[:1] == b"\x01" and fw.payload[1:].decode()
    (device,) = talk(13, 1, b"\x02")
    assert device.payload[:1] == b"\x02"
    assert talk(13, 0, b"\x03\x01") == [CrtpPacket(13, 0, b"\x03\x01", 3)]  # echoed
