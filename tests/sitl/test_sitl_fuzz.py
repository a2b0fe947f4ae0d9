"""Hostile datagrams against a real SITL process: it survives, ignores, counts.

Hypothesis generates the datagrams (bounded: a fixed number of examples,
derandomized so a failure reproduces); they go over real UDP to the SITL's
port, then a flood of garbage follows. Afterwards the vehicle must still
answer, be exactly as it was (disarmed, same mode, same place, same
parameters, same stream rates) and its rejection counters must have grown.
"""

import math
import re
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2
from sitl_harness import GCS_COMPID, GCS_SYSID, sitl_client

from protocol.codec import Codec
from protocol.enums import (
    TYPE_MASK_ATTITUDE,
    MavCmd,
    MavComponent,
    MavMessageId,
    MavParamType,
    MavResult,
)
from protocol.messages import (
    AutopilotVersion,
    CommandLong,
    Heartbeat,
    LocalPositionNed,
    ParamRequestList,
    ParamSet,
    ParamValue,
    Ping,
    SetAttitudeTarget,
    StatusText,
)
from protocol.modes import BaseMode, Px4MainMode, mode_name
from sitl.crtp.server import REASONS as CRTP_REASONS
from sitl.px4.rejections import REASONS, RejectionLog

EXAMPLES = 1500
FLOOD = 20_000
ARM, SET_MODE = MavCmd.COMPONENT_ARM_DISARM, MavCmd.DO_SET_MODE
SET_INTERVAL, REQUEST_MESSAGE = MavCmd.SET_MESSAGE_INTERVAL, MavCmd.REQUEST_MESSAGE
STATE_CHANGING_IDS = {
    MavMessageId.PARAM_SET,
    MavMessageId.COMMAND_INT,
    MavMessageId.COMMAND_LONG,
    MavMessageId.SET_ATTITUDE_TARGET,
}
AUTOPILOT = MavComponent.AUTOPILOT
GCS = Codec(GCS_SYSID, GCS_COMPID)
SPOOF = Codec(1, AUTOPILOT)  # claims to be the vehicle itself

pytestmark = pytest.mark.timeout(60)
NAN, INF = float("nan"), float("inf")
non_finite = st.sampled_from([NAN, INF, -INF])


def frame(msg_id: int, payload: bytes, v1: bool = False, crc_ok: bool = True) -> bytes:
    """A MAVLink frame from 245/190 with any payload and (by default) a good CRC."""
    if v1:
        header = bytes([0xFE, len(payload), 0, GCS_SYSID, GCS_COMPID, msg_id])
    else:
        header = bytes([0xFD, len(payload), 0, 0, 0, GCS_SYSID, GCS_COMPID])
        header += msg_id.to_bytes(3, "little")
    crc = mavlink2.x25crc(header[1:] + payload)
    extra = (
        mavlink2.mavlink_map[msg_id].crc_extra if msg_id in mavlink2.mavlink_map else 0
    )
    crc.accumulate(bytes([extra]))
    return header + payload + struct.pack("<H", crc.crc ^ (0 if crc_ok else 0x5A5A))


def encode(msg, codec: Codec = GCS) -> bytes:
    return codec.encode(msg)


def command(cmd: int, **params: float) -> CommandLong:
    return CommandLong(
        target_system=1, target_component=AUTOPILOT, command=cmd, **params
    )


harmless_ids = st.sampled_from(
    sorted(set(mavlink2.mavlink_map) - STATE_CHANGING_IDS)
)  # fmt: skip
harmless_v1_ids = harmless_ids.filter(lambda i: i < 256)
unknown_ids = st.integers(0, 2**24 - 1).filter(lambda i: i not in mavlink2.mavlink_map)
payloads = st.binary(max_size=255)
bad_arm = st.one_of(non_finite, st.floats(1.5001, 1e30), st.floats(-1e30, -0.5001))
bad_byte = st.one_of(non_finite, st.floats(255.5, 1e30), st.floats(-1e30, -0.5))
valid_frames = st.sampled_from([
    encode(Ping(time_usec=1, seq=1, target_system=0, target_component=0)),
    encode(command(ARM, param1=1.0)),
    encode(ParamRequestList(target_system=1, target_component=AUTOPILOT)),
])  # fmt: skip


@st.composite
def truncated(draw) -> bytes:
    data = draw(valid_frames)
    return data[: draw(st.integers(1, len(data) - 1))]


@st.composite
def corrupted(draw) -> bytes:
    data = bytearray(draw(valid_frames))
    i = draw(st.integers(1, len(data) - 1))  # keep the start marker
    data[i] ^= draw(st.integers(1, 255))
    return bytes(data)


@st.composite
def bad_setpoint(draw) -> bytes:
    q = tuple(draw(st.floats(width=32)) for _ in range(4))
    thrust = draw(
        st.one_of(non_finite, st.floats(1.001, 1e30), st.floats(-1e30, -1e-6))
    )
    msg = SetAttitudeTarget(time_boot_ms=0, target_system=1,
                            target_component=AUTOPILOT, type_mask=TYPE_MASK_ATTITUDE,
                            q_ned_frd=q, thrust=thrust)  # fmt: skip
    return encode(msg)


@st.composite
def bad_command(draw) -> bytes:
    kind = draw(st.sampled_from(["arm", "mode", "interval", "request"]))
    if kind == "arm":
        msg = command(ARM, param1=draw(bad_arm), param2=draw(st.floats(width=32)))
    elif kind == "mode":
        # in range (OFFBOARD's base and main mode, a sub-mode); spoil one of them
        params = [float(BaseMode.CUSTOM_MODE_ENABLED), float(Px4MainMode.OFFBOARD), 3.0]
        params[draw(st.integers(0, 2))] = draw(bad_byte)
        msg = command(SET_MODE, param1=params[0], param2=params[1], param3=params[2])
    elif kind == "interval":
        position = float(MavMessageId.LOCAL_POSITION_NED)
        msg = command(SET_INTERVAL, param1=position, param2=draw(non_finite))
    else:
        msg = command(REQUEST_MESSAGE, param1=draw(st.one_of(non_finite, bad_byte)))
    return encode(msg)


@st.composite
def bad_param(draw) -> bytes:
    name = draw(st.sampled_from(["COM_OF_LOSS_T", "COM_DISARM_LAND", "CF_MASS"]))
    return encode(ParamSet(target_system=1, target_component=AUTOPILOT,
                           param_id=name, param_value=draw(non_finite),
                           param_type=MavParamType.REAL32))  # fmt: skip


@st.composite
def misaddressed(draw) -> bytes:
    target = draw(st.integers(2, 255))
    msg = CommandLong(
        target_system=target, target_component=AUTOPILOT, command=ARM, param1=1
    )
    return encode(msg)


hostile = st.one_of(
    st.binary(max_size=600),  # random bytes
    st.binary(max_size=300).map(lambda b: b"\xfd" + b),  # v2-looking
    st.binary(max_size=300).map(lambda b: b"\xfe" + b),  # v1-looking
    truncated(),
    corrupted(),
    st.builds(frame, harmless_ids, payloads),  # valid, any message
    st.builds(frame, harmless_v1_ids, payloads, st.just(True)),  # MAVLink 1
    st.builds(frame, harmless_ids, payloads, st.just(False), st.just(False)),  # CRC
    st.builds(frame, unknown_ids, payloads),  # ids no dialect knows
    bad_setpoint(),
    bad_command(),
    bad_param(),
    misaddressed(),
    st.just(encode(command(ARM, param1=1.0), SPOOF)),  # our own sysid
    st.lists(st.sampled_from([b"\xfd\x09", b"\xfe", b"\x00" * 8]), max_size=50).map(
        b"".join
    ),
)


def vehicle_state(c) -> tuple:
    """(armed, mode, position) from fresh telemetry, and the parameter table."""
    hb = c.wait_for(Heartbeat, timeout=3.0).message
    lpn = c.wait_for(LocalPositionNed).message
    c.send(ParamRequestList(target_system=1, target_component=AUTOPILOT))
    first = c.wait_for(ParamValue).message
    params = {first.param_id: first.param_value}
    while len(params) < first.param_count:
        value = c.wait_for(ParamValue).message
        params[value.param_id] = value.param_value
    armed = bool(hb.base_mode & BaseMode.SAFETY_ARMED)
    return armed, mode_name(hb.custom_mode), lpn.pos_ned, params


@pytest.mark.flight
def test_hostile_datagrams_neither_crash_nor_stall_nor_change_the_vehicle():
    """Fuzz + flood: still answering, state unchanged, rejections counted."""
    with sitl_client() as c:
        before = vehicle_state(c)
        sent = 0

        @settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                  database=None, suppress_health_check=list(HealthCheck))  # fmt: skip
        @given(hostile)
        def fuzz(datagram: bytes) -> None:
            nonlocal sent
            if datagram:
                assert c.link.send_raw(datagram)
                sent += 1
            if sent % 100 == 0:
                c.pump(0.002)  # keep our receive buffer drained

        fuzz()
        for k in range(FLOOD):
            c.link.send_raw(struct.pack("<I", k) * 8)
            sent += 1
        c.pump(0.5)
        assert c.process.poll() is None
        after = vehicle_state(c)
        c.send(Ping(time_usec=7, seq=7, target_system=0, target_component=0))
        c.wait_for(Ping, lambda r: r.message.seq == 7)
        ack = c.command(REQUEST_MESSAGE, MavMessageId.AUTOPILOT_VERSION)
        assert ack.result == MavResult.ACCEPTED
        c.wait_for(AutopilotVersion)
        rates = c.pump(1.0)
        texts = [r.message.text for r in c.seen if isinstance(r.message, StatusText)]
        c.process.terminate()
        assert c.process.wait(timeout=5) == 0
        log = c.log()
    assert before[:2] == after[:2] == (False, "AUTO.LOITER")
    assert after[2] == pytest.approx(before[2], abs=1e-3)  # still where it stood
    assert after[3] == before[3]  # no parameter changed
    assert all(math.isfinite(v) for v in after[3].values())
    beats = sum(isinstance(r.message, Heartbeat) for r in rates)
    positions = sum(isinstance(r.message, LocalPositionNed) for r in rates)
    assert 1 <= beats <= 2 and positions == pytest.approx(50, abs=8)  # streams intact
    assert any(t.startswith("rejected bad_crc") for t in texts)
    summary = re.search(r"received (\d+) datagrams, (\d+) frames; rejected: (.*)", log)
    assert summary, log
    counts = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", summary.group(3))}
    print(f"fuzz: {sent} datagrams sent, SITL received {summary.group(1)};"
          f" rejected {counts}")  # fmt: skip
    for reason in ("garbage", "truncated", "bad_crc", "unknown_id", "setpoint",
                   "bad_command", "bad_param", "other_system", "own_system",
                   "unknown_message"):  # fmt: skip
        assert counts.get(reason, 0) > 0, (reason, counts)


def test_rejection_log_tells_each_reason_once_then_rate_limited_summaries():
    """First occurrence per reason at once; then one summary per period; quiet ones."""
    log = RejectionLog(period_s=5.0)
    codec, server = {"bad_crc": 1}, {"other_system": 3}
    assert log.update(0.0, codec, server) == [
        "rejected bad_crc: a frame with a wrong checksum"
    ]
    codec["bad_crc"] = 50
    assert [log.update(t / 10, codec, server) for t in range(1, 50)] == [[]] * 49
    assert log.update(5.0, codec, server) == ["rejected: bad_crc=50 other_system=3"]
    assert log.update(20.0, codec, server) == []  # nothing new: nothing said
    server["other_system"] = 1000  # normal traffic for another vehicle
    assert log.update(30.0, codec, server) == []
    server["bad_command"] = 1
    assert log.update(30.1, codec, server) == [
        "rejected bad_command: a command with non-finite or out-of-range parameters"
    ]


def test_rejection_log_explains_the_crtp_reasons_the_runner_gives_it():
    """A CRTP-only reason is explained, not 'see the log', with CRTP's reasons."""
    crtp = {"crtp_oversize": 2}
    assert RejectionLog().update(0.0, crtp) == ["rejected crtp_oversize: see the log"]
    log = RejectionLog(reasons=REASONS | CRTP_REASONS)
    assert log.update(0.0, crtp) == [
        "rejected crtp_oversize: a CRTP datagram over 31 bytes"
    ]
