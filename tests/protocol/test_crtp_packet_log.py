"""The CRTP packet log (protocol.crtp.packet_log): its bytes, read back, torn tails."""

import struct

import pytest

from protocol.crtp.packet_log import (
    MAGIC,
    RECEIVED,
    SENT,
    PacketLogWriter,
    read_packet_log,
)
from protocol.crtp.payloads import RPYT
from protocol.errors import ProtocolError

SETPOINT = bytes([0x3C]) + RPYT.pack(1.0, -2.0, 3.0, 36000)
LOG_DATA = bytes([0x5E, 1, 10, 0, 0]) + struct.pack("<ff", 0.5, -0.25)


def test_records_are_time_direction_length_bytes_after_the_magic(tmp_path):
    path = tmp_path / "f.crtplog"
    log = PacketLogWriter(path)
    log.write(1_700_000_000_000_001, SENT, SETPOINT)
    log.write(1_700_000_000_000_002, RECEIVED, LOG_DATA)
    log.close()
    raw = path.read_bytes()
    assert raw[:8] == MAGIC == b"CRTPLOG1"
    t, direction, n = struct.unpack_from(">QBB", raw, 8)
    assert (t, direction, n) == (1_700_000_000_000_001, 1, len(SETPOINT))
    assert raw[18 : 18 + n] == SETPOINT
    assert len(raw) == 8 + 10 + len(SETPOINT) + 10 + len(LOG_DATA)


def test_read_back_with_port_channel_and_payload(tmp_path):
    path = tmp_path / "f.crtplog"
    log = PacketLogWriter(path)
    log.write(5, SENT, SETPOINT)
    log.write(6, RECEIVED, LOG_DATA)
    log.close()
    sent, received = read_packet_log(path)
    assert (sent.unix_time_us, sent.direction, sent.port, sent.channel) == (
        5,
        SENT,
        3,
        0,
    )
    assert RPYT.unpack(sent.payload) == (1.0, -2.0, 3.0, 36000)
    assert (received.port, received.channel) == (5, 2)
    assert received.payload[0] == 1 and received.direction == RECEIVED


def test_a_torn_last_record_is_dropped_the_rest_read(tmp_path):
    path = tmp_path / "f.crtplog"
    log = PacketLogWriter(path)
    for k in range(10):
        log.write(k, SENT, SETPOINT)
    log.close()
    raw = path.read_bytes()
    path.write_bytes(raw[:-5])  # a kill in the middle of the last write
    assert [p.unix_time_us for p in read_packet_log(path)] == list(range(9))


def test_buffered_records_reach_the_file_by_the_flush_interval(tmp_path, monkeypatch):
    clock = [0.0]
    monkeypatch.setattr("protocol.record_file.time.monotonic", lambda: clock[0])
    path = tmp_path / "f.crtplog"
    log = PacketLogWriter(path)
    log.write(1, SENT, SETPOINT)
    assert read_packet_log(path) == []  # still buffered
    clock[0] = 0.3
    log.flush_if_due()
    assert len(read_packet_log(path)) == 1  # a kill now loses nothing
    log.close()


def test_not_a_packet_log_and_bad_records_are_named(tmp_path):
    path = tmp_path / "x.tlog"
    path.write_bytes(MAGIC[:3])
    assert read_packet_log(path) == []  # killed while writing the magic
    path.write_bytes(b"\x00" * 20)
    with pytest.raises(ProtocolError, match="not a CRTP packet log"):
        read_packet_log(path)
    path.write_bytes(MAGIC + struct.pack(">QBB", 1, 7, 1) + b"\x3c")
    with pytest.raises(ProtocolError, match="direction 7"):
        read_packet_log(path)
    with pytest.raises(ProtocolError, match="cannot open"):
        PacketLogWriter(tmp_path / "missing" / "f.crtplog")
    log = PacketLogWriter(tmp_path / "ok.crtplog")
    with pytest.raises(ProtocolError, match="0 bytes"):
        log.write(1, SENT, b"")
    log.close()
    with pytest.raises(ProtocolError, match="closed"):
        log.write(1, SENT, SETPOINT)
