"""protocol.crtp: header byte, payload limits, type codes, TOC, payload layouts."""

import math
import struct

import pytest

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket, decode_packet
from protocol.crtp.payloads import (
    ExtPose,
    Rpyt,
    decode_ext_pose,
    decode_ext_position,
    decode_log_header,
    decode_rpyt,
    encode_ext_pose,
    encode_ext_position,
    encode_log_data,
    encode_rpyt,
)
from protocol.crtp.ports import Port
from protocol.crtp.toc import TocEntry, decode_item_reply, item_reply, toc_crc
from protocol.crtp.types import (
    LOG_TYPES,
    PARAM_TYPES,
    coerce,
    log_type,
    pack_value,
    param_type,
    unpack_value,
)


def test_header_bits_port_link_channel():
    pk = CrtpPacket(Port.PARAM, 3, b"\x01", link_bits=3)
    assert pk.header == 0x2F == (2 << 4) | (3 << 2) | 3
    assert decode_packet(bytes([0x5C, 3])) == CrtpPacket(5, 0, b"\x03", 3)
    assert pk.reply(b"").header == 0x23  # the firmware's link bits: 0
    assert decode_packet(b"\xff").is_null and decode_packet(b"\xf3").is_null
    assert not decode_packet(b"\xfc").is_null  # echo


def test_limits_name_the_field_value_and_expectation():
    with pytest.raises(CrtpError, match=r"port = 16: expected 0 \.\.\. 15"):
        CrtpPacket(16, 0)
    with pytest.raises(CrtpError, match=r"channel = 4: expected 0 \.\.\. 3"):
        CrtpPacket(0, 4)
    with pytest.raises(CrtpError, match="31 bytes: expected at most 30") as e:
        CrtpPacket(0, 0, bytes(31))
    assert e.value.reason == "crtp_oversize"
    assert len(CrtpPacket(0, 0, bytes(30)).to_bytes()) == 31
    with pytest.raises(CrtpError) as e:
        decode_packet(b"")
    assert e.value.reason == "crtp_empty"
    with pytest.raises(CrtpError, match="32 bytes: expected at most 31"):
        decode_packet(bytes(32))


def test_type_codes_and_formats_as_cflib_reads_them():
    assert {c: t.fmt for c, t in LOG_TYPES.items()} == {
        1: "<B", 2: "<H", 3: "<I", 4: "<b", 5: "<h", 6: "<i", 7: "<f", 8: "<e",
    }  # fmt: skip
    assert param_type(0x46).fmt == "<f" and param_type(0x08).size == 1
    assert log_type(0x77).name == "float"  # low nibble: fetch as
    assert sorted(PARAM_TYPES) == [0, 1, 2, 3, 5, 6, 7, 8, 9, 10, 11]
    with pytest.raises(CrtpError, match="log type 9"):
        log_type(9)
    with pytest.raises(CrtpError, match="param type 4"):
        param_type(4)


def test_values_convert_as_a_c_cast_saturated():
    u8, i16, fp16 = LOG_TYPES[1], LOG_TYPES[5], LOG_TYPES[8]
    assert coerce(u8, 3.9) == 3 and coerce(u8, -2.0) == 0 and coerce(u8, 300) == 255
    assert coerce(i16, -1e9) == -32768 and coerce(i16, math.nan) == 0
    assert struct.unpack("<e", pack_value(fp16, 1e9))[0] == 65504.0
    assert unpack_value(PARAM_TYPES[6], struct.pack("<f", 1.5)) == 1.5
    with pytest.raises(CrtpError, match="float value of 5 bytes: expected 4"):
        unpack_value(PARAM_TYPES[6], bytes(5))


def test_toc_item_round_trip_and_name_limits():
    entry = TocEntry(300, 0x07, "stateEstimate", "vx")
    payload = item_reply(entry)
    assert payload == b"\x02\x2c\x01\x07stateEstimate\x00vx\x00"
    assert decode_item_reply(payload) == entry
    with pytest.raises(CrtpError, match="at most 24 characters"):
        TocEntry(0, 7, "g" * 20, "name5")
    with pytest.raises(CrtpError, match="without '.'"):
        TocEntry(0, 7, "a.b", "c")
    a, b = TocEntry(0, 7, "a", "b"), TocEntry(1, 7, "a", "c")
    assert toc_crc([a, b]) != toc_crc([b, a]) != toc_crc([a, b], seed=1)


def test_payload_layouts():
    sp = Rpyt(1.0, -2.0, 3.0, 40000)
    assert encode_rpyt(sp) == struct.pack("<fffH", 1.0, -2.0, 3.0, 40000)
    assert decode_rpyt(encode_rpyt(sp)) == sp and len(encode_rpyt(sp)) == 14
    with pytest.raises(CrtpError, match="setpoint of 13 bytes: expected 14"):
        decode_rpyt(bytes(13))
    assert decode_ext_position(encode_ext_position((1.0, 2.0, 3.0))).position_world == (
        1.0, 2.0, 3.0,
    )  # fmt: skip
    pose = ExtPose((1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))
    assert (
        len(encode_ext_pose(pose)) == 29
        and decode_ext_pose(encode_ext_pose(pose)) == pose
    )
    with pytest.raises(CrtpError, match="pose type 9"):
        decode_ext_pose(b"\x09" + bytes(28))
    data = encode_log_data(3, (1 << 24) + 5, b"\x01\x02")
    assert data == b"\x03\x05\x00\x00\x01\x02"  # the u24 ms wraps
    assert decode_log_header(data) == (3, 5, b"\x01\x02")
