"""protocol.codec, protocol.messages and protocol.signing, without sockets."""

import dataclasses
import math
import os
import struct
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from protocol import messages as m
from protocol.codec import Codec, Received
from protocol.enums import (
    TYPE_MASK_ATTITUDE,
    AttitudeTargetMask,
    EstimatorType,
    MavAutopilot,
    MavCmd,
    MavParamType,
    MavResult,
    MavSeverity,
    MavType,
)
from protocol.errors import DecodeError, ProtocolError, SigningKeyError
from protocol.modes import BaseMode, LandedState, MavState, Px4MainMode, px4_custom_mode
from protocol.signing import (
    SIGNING_EPOCH_UNIX_S,
    SigningConfig,
    load_signing_key,
    write_signing_key,
)

NAN = math.nan
KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))

SAMPLES = (
    m.Heartbeat(
        type=MavType.QUADROTOR,
        autopilot=MavAutopilot.PX4,
        base_mode=BaseMode.CUSTOM_MODE_ENABLED | BaseMode.SAFETY_ARMED,
        custom_mode=px4_custom_mode(Px4MainMode.OFFBOARD),
        system_status=MavState.ACTIVE,
    ),
    m.SysStatus(
        onboard_control_sensors_present=1 << 28 | 0b111,
        onboard_control_sensors_enabled=0b111,
        onboard_control_sensors_health=1 << 28,
        load_percent=12.3,
        voltage_battery_v=12.345,
        current_battery_a=-1.5,
        battery_remaining_percent=57.0,
        drop_rate_comm_percent=0.25,
        errors_comm=3,
        errors_count1=1,
        errors_count2=2,
        errors_count3=3,
        errors_count4=4,
        onboard_control_sensors_present_extended=1,
        onboard_control_sensors_enabled_extended=1,
        onboard_control_sensors_health_extended=1,
    ),
    m.SystemTime(time_unix_usec=1_700_000_000_123_456, time_boot_ms=123_456),
    m.Ping(time_usec=1_700_000_000_000_001, seq=7, target_system=1, target_component=1),
    m.Timesync(tc1=0, ts1=1_700_000_000_000_000_123),
    m.ParamRequestRead(
        target_system=1, target_component=1, param_id="MPC_THR_HOVER", param_index=-1
    ),
    m.ParamRequestList(target_system=1, target_component=1),
    m.ParamValue(
        param_id="ABCDEFGHIJKLMNOP",  # 16 characters: no NUL terminator on the wire
        param_value=0.375,
        param_type=MavParamType.REAL32,
        param_count=42,
        param_index=3,
    ),
    m.ParamSet(
        target_system=1,
        target_component=1,
        param_id="COM_OF_LOSS_T",
        param_value=1.5,
        param_type=MavParamType.REAL32,
    ),
    m.Attitude(
        time_boot_ms=10, roll=0.125, pitch=-0.25, yaw=3.0, rates_frd=(0.5, -0.5, 1.0)
    ),
    m.AttitudeQuaternion(
        time_boot_ms=11,
        q_ned_frd=(0.5, -0.5, 0.25, 0.75),
        rates_frd=(0.0, 0.125, -2.0),
        repr_offset_q=(1.0, 0.0, 0.0, 0.0),
    ),
    m.LocalPositionNed(
        time_boot_ms=12, pos_ned=(1.5, -2.0, -1.0), vel_ned=(0.25, 0.0, -0.5)
    ),
    m.SetAttitudeTarget(
        time_boot_ms=13,
        target_system=1,
        target_component=1,
        type_mask=TYPE_MASK_ATTITUDE,
        q_ned_frd=(0.5, 0.5, -0.5, 0.5),
        thrust=0.625,
        rates_frd=(0.25, -0.25, 0.5),
        thrust_body=(0.0, 0.125, -0.5),
    ),
    m.AttitudeTarget(
        time_boot_ms=14,
        type_mask=AttitudeTargetMask.ATTITUDE_IGNORE,
        q_ned_frd=(1.0, 0.0, 0.0, 0.0),
        thrust=0.5,
        rates_frd=(0.0, 0.0, 1.5),
    ),
    m.CommandLong(
        target_system=1,
        target_component=1,
        command=MavCmd.COMPONENT_ARM_DISARM,
        confirmation=2,
        param1=1.0,
        param2=21196.0,
        param7=NAN,
    ),
    m.CommandInt(
        target_system=1,
        target_component=1,
        frame=mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command=mavlink2.MAV_CMD_DO_REPOSITION,
        param4=NAN,
        x=473_977_418,
        y=85_455_939,
        z=10.5,
    ),
    m.CommandAck(
        command=MavCmd.DO_SET_MODE,
        result=MavResult.TEMPORARILY_REJECTED,
        progress=255,
        result_param2=-7,
        target_system=245,
        target_component=190,
    ),
    m.MissionRequestList(
        target_system=1,
        target_component=1,
        mission_type=mavlink2.MAV_MISSION_TYPE_RALLY,
    ),
    m.MissionCount(target_system=245, target_component=190, count=0),
    m.StatusText(
        severity=MavSeverity.INFO,
        text="Switching to Offboard is currently not available",
    ),
    m.AutopilotVersion(
        capabilities=0b1110_0000_1110,
        flight_sw_version=0x010F_0000,
        middleware_sw_version=1,
        os_sw_version=2,
        board_version=3,
        flight_custom_version=b"abcdef12",
        middleware_custom_version=b"\x01",
        vendor_id=0x26AC,
        product_id=0x11,
        uid=123_456_789,
        uid2=bytes(range(18)),
    ),
    m.HomePosition(
        latitude_deg=47.3977418,
        longitude_deg=8.5455939,
        altitude_m=488.123,
        pos_ned=(0.5, 0.25, -0.125),
        q=(1.0, 0.0, 0.0, 0.0),
        approach_ned=(0.0, 0.0, -1.0),
        time_usec=5,
    ),
    m.ExtendedSysState(
        vtol_state=mavlink2.MAV_VTOL_STATE_UNDEFINED, landed_state=LandedState.IN_AIR
    ),
    m.BatteryStatus(
        id=1,
        battery_function=mavlink2.MAV_BATTERY_FUNCTION_ALL,
        type=mavlink2.MAV_BATTERY_TYPE_LION,
        temperature_degc=25.5,
        voltages_v=(4.2, 4.1, 4.15) + (NAN,) * 7,
        current_battery_a=10.25,
        current_consumed_c=3600.0,
        energy_consumed_j=12300.0,
        battery_remaining_percent=80.0,
        time_remaining=600,
        charge_state=mavlink2.MAV_BATTERY_CHARGE_STATE_OK,
        voltages_ext_v=(3.9, NAN, NAN, NAN),
        mode=mavlink2.MAV_BATTERY_MODE_UNKNOWN,
        fault_bitmask=mavlink2.MAV_BATTERY_FAULT_CELL_FAIL,
    ),
    m.Odometry(
        time_usec=1_700_000_000_000_000,
        pos_ned=(1.0, 2.0, -1.5),
        q_ned_frd=(0.5, 0.5, -0.5, 0.5),
        vel_frd=(NAN, NAN, NAN),
        rates_frd=(0.125, 0.0, -0.25),
        pose_covariance=(0.015625,) + (0.0,) * 20,
        reset_counter=1,
        estimator_type=EstimatorType.MOCAP,
        quality=100,
    ),
    m.AttPosMocap(
        time_usec=42, q_ned_frd=(0.0, 0.0, 0.0, 1.0), pos_ned=(0.5, -0.5, -1.25)
    ),
    m.FileTransferProtocol(
        target_system=1, target_component=1, payload=bytes([0, 0, 129, 0, 0, 0, 2])
    ),
    m.RequestDataStream(
        target_system=1,
        target_component=1,
        req_stream_id=mavlink2.MAV_DATA_STREAM_ALL,
        req_message_rate=4,
        start_stop=1,
    ),
    m.FollowTarget(
        timestamp=123,
        est_capabilities=0b11,
        lat_deg=47.3977418,
        lon_deg=-8.5455939,
        alt=500.5,
        vel=(1.0, 0.0, -0.5),
        acc=(0.0, 0.25, 0.0),
        attitude_q=(1.0, 0.0, 0.0, 0.0),
        rates=(0.0, 0.0, 0.5),
        position_cov=(1.5, 3.0, 0.0),
        custom_state=9,
    ),
)


def normalised(value: object) -> object:
    """``value`` with NaN replaced by a marker, so NaN compares equal to NaN."""
    if dataclasses.is_dataclass(value):
        fields = dataclasses.fields(value)
        return (type(value), *(normalised(getattr(value, f.name)) for f in fields))
    if isinstance(value, tuple):
        return tuple(normalised(v) for v in value)
    if isinstance(value, float) and math.isnan(value):
        return "NaN"
    return value


def round_trip(msg: m.Message, codec: Codec | None = None) -> Received:
    codec = codec or Codec(1, 1)
    (received,) = codec.decode(codec.encode(msg))
    return received


def v2_frame(msg_id: int, payload: bytes, crc_extra: int, sysid: int = 9) -> bytes:
    """A hand-made unsigned MAVLink 2 frame."""
    header = struct.pack(
        "<BBBBBBBHB", 0xFD, len(payload), 0, 0, 0, sysid, 1, msg_id & 0xFFFF, 0
    )
    crc = mavlink2.x25crc(header[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def v1_frame(msg_id: int, payload: bytes, crc_extra: int, sysid: int = 9) -> bytes:
    """A hand-made MAVLink 1 frame (pymavlink's v1 keeps the extension bytes)."""
    header = struct.pack("<BBBBBB", 0xFE, len(payload), 0, sysid, 1, msg_id)
    crc = mavlink2.x25crc(header[1:] + payload)
    crc.accumulate(bytes([crc_extra]))
    return header + payload + struct.pack("<H", crc.crc)


def pymavlink_frame(pmsg: mavlink2.MAVLink_message, *, mavlink1: bool = False) -> bytes:
    mav = mavlink2.MAVLink(file=None, srcSystem=9, srcComponent=1)
    return pmsg.pack(mav, force_mavlink1=mavlink1)


HEARTBEAT = SAMPLES[0]


def test_samples_cover_the_subset():
    """Every message class of the subset has a round-trip sample."""
    assert {type(s) for s in SAMPLES} == set(m.MESSAGE_TYPES.values())


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda s: type(s).__name__)
def test_round_trip_every_message(msg):
    """Encode then decode gives back equal fields (NaN equal to NaN)."""
    received = round_trip(msg)
    assert normalised(received.message) == normalised(msg)
    assert (received.src_system, received.src_component) == (1, 1)
    assert received.mavlink_version == 2
    assert not received.signed


def test_quaternion_order_on_the_wire():
    """q_ned_frd [w, x, y, z] lands in q1..q4 and q[0..3] as MAVLink defines."""
    q = (0.5, -0.5, 0.25, 0.75)
    frame = Codec(1, 1).encode(m.AttitudeQuaternion(time_boot_ms=0, q_ned_frd=q))
    plain = mavlink2.MAVLink(file=None).decode(bytearray(frame))
    assert (plain.q1, plain.q2, plain.q3, plain.q4) == q
    setpoint = m.SetAttitudeTarget(
        time_boot_ms=0,
        target_system=1,
        target_component=1,
        type_mask=TYPE_MASK_ATTITUDE,
        q_ned_frd=q,
        thrust=0.5,
    )
    plain = mavlink2.MAVLink(file=None).decode(bytearray(Codec(1, 1).encode(setpoint)))
    assert tuple(plain.q) == q
    assert round_trip(setpoint).message.q_ned_frd == q


def test_nan_survives_in_odometry_velocity():
    """Unknown velocity (NaN) in ODOMETRY decodes as NaN, not as a number."""
    odometry = m.Odometry(
        time_usec=1, pos_ned=(0.0, 0.0, -1.0), q_ned_frd=(1.0, 0.0, 0.0, 0.0)
    )
    decoded = round_trip(odometry).message
    assert all(math.isnan(v) for v in decoded.vel_frd)
    assert decoded.pos_ned == (0.0, 0.0, -1.0)


def test_inf_is_carried_not_validated():
    """Non-finite floats pass through the codec; receivers validate."""
    msg = m.LocalPositionNed(
        time_boot_ms=0, pos_ned=(math.inf, 0.0, 0.0), vel_ned=(0.0, -math.inf, NAN)
    )
    decoded = round_trip(msg).message
    assert decoded.pos_ned[0] == math.inf and decoded.vel_ned[1] == -math.inf


f32 = st.floats(width=32, allow_nan=False)


@given(
    q=st.tuples(f32, f32, f32, f32),
    rates=st.tuples(f32, f32, f32),
    thrust=f32,
    thrust_body=st.tuples(f32, f32, f32),
    mask=st.integers(0, 255),
    boot_ms=st.integers(0, 2**32 - 1),
)
def test_set_attitude_target_round_trip_property(
    q, rates, thrust, thrust_body, mask, boot_ms
):
    """Any float32 setpoint, including thrust_body, survives the round trip."""
    msg = m.SetAttitudeTarget(
        time_boot_ms=boot_ms,
        target_system=1,
        target_component=1,
        type_mask=mask,
        q_ned_frd=q,
        thrust=thrust,
        rates_frd=rates,
        thrust_body=thrust_body,
    )
    assert round_trip(msg).message == msg


def test_thrust_body_is_on_the_wire_and_harmless_to_pymavlink():
    """thrust_body fills payload bytes 39..51; plain pymavlink still decodes."""
    msg = SAMPLES[12]
    frame = Codec(1, 1).encode(msg)
    assert len(frame) == 10 + 51 + 2
    assert struct.unpack("<3f", frame[10 + 39 : 10 + 51]) == msg.thrust_body
    plain = mavlink2.MAVLink(file=None).decode(bytearray(frame))
    assert plain.thrust == msg.thrust and not hasattr(plain, "thrust_body")
    zero = dataclasses.replace(msg, thrust_body=(0.0, 0.0, 0.0))
    assert len(Codec(1, 1).encode(zero)) == 10 + 39 + 2  # trailing zeros trimmed
    old_sender = pymavlink_frame(
        mavlink2.MAVLink_set_attitude_target_message(
            0, 1, 1, TYPE_MASK_ATTITUDE, [1, 0, 0, 0], 0, 0, 0, 0.5
        )
    )
    (received,) = Codec(1, 1).decode(old_sender)
    assert received.message.thrust_body == (0.0, 0.0, 0.0)


def test_sequence_numbers_increment_and_wrap():
    """Each encoded frame takes the next seq, modulo 256."""
    codec = Codec(1, 1)
    seqs = [codec.encode(HEARTBEAT)[4] for _ in range(258)]
    assert seqs[:3] == [0, 1, 2] and seqs[255:] == [255, 0, 1]


def test_encode_refuses_what_does_not_fit():
    """Out-of-range fields and foreign objects raise ProtocolError."""
    codec = Codec(1, 1)
    with pytest.raises(ProtocolError, match="cannot encode"):
        codec.encode(m.CommandAck(command=70_000, result=0))
    with pytest.raises(ProtocolError, match="expected a message"):
        codec.encode(m.Unknown(24, "GPS_RAW_INT"))
    with pytest.raises(ProtocolError, match="voltage_battery_v = inf"):
        codec.encode(m.SysStatus(voltage_battery_v=math.inf))
    with pytest.raises(ProtocolError, match="Codec system_id = 0"):
        Codec(0, 1)


def test_dataclasses_validate_shapes_and_text():
    """Wrong vector lengths and non-ASCII or long text name field and value."""
    with pytest.raises(ProtocolError, match=r"AttitudeTarget.q_ned_frd = .*4 numbers"):
        m.AttitudeTarget(time_boot_ms=0, type_mask=0, q_ned_frd=(1, 0, 0), thrust=0)
    with pytest.raises(ProtocolError, match="ASCII text of at most 50"):
        m.StatusText(severity=6, text="x" * 51)
    with pytest.raises(ProtocolError, match="ASCII"):
        m.ParamSet(
            target_system=1,
            target_component=1,
            param_id="ÄRGER",
            param_value=0,
            param_type=9,
        )
    with pytest.raises(ProtocolError, match="at most 251 bytes"):
        m.FileTransferProtocol(target_system=1, target_component=1, payload=b"x" * 252)
    converted = m.LocalPositionNed(time_boot_ms=0, pos_ned=[1, 2, 3], vel_ned=(0,) * 3)
    assert converted.pos_ned == (1.0, 2.0, 3.0)


def test_received_text_outside_ascii_is_replaced():
    """A STATUSTEXT with UTF-8 bytes decodes (with ?), it is not dropped."""
    pmsg = mavlink2.MAVLink_statustext_message(MavSeverity.INFO, "Temp 30 °C".encode())
    (received,) = Codec(1, 1).decode(pymavlink_frame(pmsg))
    assert received.message.text.startswith("Temp 30 ?")


# --- malformed input -------------------------------------------------------


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=600))
def test_random_bytes_never_raise_and_are_counted(data):
    """Random datagrams never raise; unusable bytes are counted."""
    codec = Codec(1, 1)
    frames = codec.decode(data)
    assert all(isinstance(f, Received) for f in frames)
    if data and not frames:
        assert sum(codec.rejected.values()) >= 1


@settings(max_examples=300, deadline=None)
@given(
    msg=st.sampled_from(SAMPLES),
    where=st.integers(0, 10_000),
    mask=st.integers(1, 255),
)
def test_flipped_bytes_never_raise(msg, where, mask):
    """A frame with one byte changed never raises and is counted if dropped."""
    frame = bytearray(Codec(1, 1).encode(msg))
    frame[where % len(frame)] ^= mask
    codec = Codec(1, 1)
    frames = codec.decode(bytes(frame))
    assert frames or sum(codec.rejected.values()) >= 1


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda s: type(s).__name__)
def test_truncated_frames_are_counted_and_do_not_poison(msg):
    """Every prefix of a frame is one "truncated"; the next datagram decodes."""
    codec = Codec(1, 1)
    frame = codec.encode(msg)
    for cut in range(1, len(frame)):
        assert codec.decode(frame[:cut]) == []
        assert len(codec.decode(frame)) == 1
    assert codec.rejected == {"truncated": len(frame) - 1}


def test_flipped_payload_byte_is_bad_crc_and_next_frame_survives():
    """A corrupted frame is skipped whole; the frame after it still decodes."""
    codec = Codec(1, 1)
    bad = bytearray(codec.encode(HEARTBEAT))
    bad[12] ^= 0x40
    good = codec.encode(SAMPLES[1])
    frames = codec.decode(b"\x00junk" + bytes(bad) + good)
    assert [type(f.message) for f in frames] == [m.SysStatus]
    assert codec.rejected == {"garbage": 1, "bad_crc": 1}


def test_several_frames_per_datagram():
    """A datagram may carry several frames, decoded in order."""
    codec = Codec(1, 1)
    frames = codec.decode(b"".join(codec.encode(s) for s in SAMPLES[:5]))
    assert [f.seq for f in frames] == [0, 1, 2, 3, 4]
    assert codec.rejected == {}


def test_unknown_incompat_flags_are_rejected():
    """An incompat flag other than "signed" is refused (MAVLink 2 rule)."""
    frame = bytearray(Codec(1, 1).encode(HEARTBEAT))
    frame[2] = 0x02
    codec = Codec(1, 1)
    assert codec.decode(bytes(frame)) == []
    assert codec.rejected == {"bad_flags": 1}
    with pytest.raises(DecodeError, match="bad_flags"):
        codec.decode_frame(bytes(frame))


# --- MAVLink 1 and unknown messages ----------------------------------------


def test_mavlink1_frames_of_known_messages_are_decoded():
    """A v1 HEARTBEAT (what MAVProxy sends first) decodes with version 1."""
    pmsg = mavlink2.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)
    (received,) = Codec(1, 1).decode(pymavlink_frame(pmsg, mavlink1=True))
    assert received.mavlink_version == 1
    assert received.message == m.Heartbeat(
        type=6, autopilot=8, base_mode=0, custom_mode=0, system_status=4
    )
    assert received.raw[0] == 0xFE


def test_mavlink1_frame_of_a_message_with_extensions():
    """A v1 COMMAND_ACK (base fields only) decodes with the extensions zero."""
    frame = v1_frame(77, struct.pack("<HB", 400, 0), crc_extra=143)
    (received,) = Codec(1, 1).decode(frame)
    assert received.message == m.CommandAck(command=400, result=0)
    assert received.mavlink_version == 1


def test_message_outside_the_subset_is_unknown():
    """A valid GPS_RAW_INT (in the dialect, not the subset) gives Unknown."""
    pmsg = mavlink2.MAVLink_gps_raw_int_message(0, 3, 1, 2, 3, 4, 5, 6, 7, 8)
    (received,) = Codec(1, 1).decode(pymavlink_frame(pmsg))
    assert received.message == m.Unknown(24, "GPS_RAW_INT")
    assert received.src_system == 9


def test_id_unknown_to_the_dialect_is_dropped():
    """PROTOCOL_VERSION (300) has no crc_extra here, so it cannot be checked."""
    codec = Codec(1, 1)
    frame = v2_frame(300, b"\xc8\x00\xc8\x00" + bytes(8), crc_extra=217)
    assert codec.decode(frame) == []
    assert codec.rejected == {"unknown_id": 1}


# --- signing ---------------------------------------------------------------


def signed_codec(key: bytes = KEY, link_id: int = 0, **kwargs) -> Codec:
    return Codec(1, 1, SigningConfig(key=key, link_id=link_id, **kwargs))


def test_signed_frames_verify():
    """Frames signed with the shared key are accepted and marked signed."""
    sender, receiver = signed_codec(link_id=3), Codec(2, 1, SigningConfig(key=KEY))
    frame = sender.encode(HEARTBEAT)
    assert frame[2] & 0x01 and len(frame) == 21 + 13
    (received,) = receiver.decode(frame)
    assert received.signed and received.message == HEARTBEAT
    assert frame[-13] == 3  # link id


def test_signing_timestamp_follows_the_wall_clock():
    """Outgoing timestamps are 10 µs units since 2015-01-01, near now."""
    frame = signed_codec().encode(HEARTBEAT)
    stamp = int.from_bytes(frame[-12:-6], "little")
    now = (time.time() - SIGNING_EPOCH_UNIX_S) * 1e5
    assert abs(stamp - now) < 5e5  # 5 s


def test_unsigned_and_wrongly_signed_frames_are_rejected():
    """With a key, unsigned frames and other keys' signatures are dropped."""
    receiver = signed_codec()
    assert receiver.decode(Codec(5, 1).encode(HEARTBEAT)) == []
    assert receiver.decode(signed_codec(key=OTHER_KEY).encode(HEARTBEAT)) == []
    pmsg = mavlink2.MAVLink_heartbeat_message(
        MavType.GCS, MavAutopilot.INVALID, 0, 0, MavState.ACTIVE, 3
    )
    assert receiver.decode(pymavlink_frame(pmsg, mavlink1=True)) == []
    assert receiver.rejected == {"unsigned": 2, "bad_signature": 1}


def test_replayed_frame_is_rejected():
    """The same signed frame twice: the second has an old timestamp."""
    sender, receiver = signed_codec(), signed_codec()
    frame = sender.encode(HEARTBEAT)
    assert len(receiver.decode(frame)) == 1
    assert receiver.decode(frame) == []
    assert receiver.rejected == {"old_timestamp": 1}


def test_forged_future_timestamp_does_not_lock_out_the_sender():
    """A bad signature must not advance the stream's replay timestamp."""
    sender, receiver = signed_codec(), signed_codec()
    forged = bytearray(sender.encode(HEARTBEAT))
    forged[-12:-6] = (2**48 - 1).to_bytes(6, "little")
    assert receiver.decode(bytes(forged)) == []
    assert len(receiver.decode(sender.encode(HEARTBEAT))) == 1
    assert receiver.rejected == {"bad_signature": 1}


def test_accept_unsigned_lets_listed_messages_through():
    """accept_unsigned names pass unsigned; others still need a signature."""
    receiver = signed_codec(accept_unsigned=frozenset({"HEARTBEAT"}))
    plain = Codec(5, 1)
    (received,) = receiver.decode(plain.encode(HEARTBEAT))
    assert not received.signed
    assert receiver.decode(plain.encode(SAMPLES[14])) == []  # COMMAND_LONG
    assert receiver.rejected == {"unsigned": 1}
    (received,) = receiver.decode(signed_codec(key=OTHER_KEY).encode(HEARTBEAT))
    assert not received.signed  # listed: a bad signature counts as none (as in C)


def test_signed_frames_without_a_key_are_accepted_unverified():
    """A codec without signing reads signed traffic (signing does not encrypt)."""
    (received,) = Codec(2, 1).decode(signed_codec().encode(HEARTBEAT))
    assert received.message == HEARTBEAT and not received.signed


def test_signing_config_checks_and_hides_the_key():
    """Key length, link id and message names are checked; repr hides the key."""
    with pytest.raises(ProtocolError, match="31 bytes, expected 32"):
        SigningConfig(key=bytes(31))
    with pytest.raises(ProtocolError, match="link_id = 256"):
        SigningConfig(key=KEY, link_id=256)
    with pytest.raises(ProtocolError, match="RADIO_STAT"):
        Codec(1, 1, SigningConfig(key=KEY, accept_unsigned=frozenset({"RADIO_STAT"})))
    assert KEY.hex() not in repr(SigningConfig(key=KEY)) and "key" not in repr(
        SigningConfig(key=KEY)
    )


# --- key files -------------------------------------------------------------


def key_file(tmp_path, text: str, mode: int = 0o600):
    path = tmp_path / "key.hex"
    path.write_text(text)
    os.chmod(path, mode)
    return path


def test_key_file_0600_is_accepted(tmp_path):
    """64 hex characters plus a newline, mode 0600: the key."""
    assert load_signing_key(key_file(tmp_path, KEY.hex().upper() + "\n")) == KEY


def test_key_file_open_to_others_is_refused(tmp_path):
    """Mode 0644 is refused with the path and a chmod 600 hint."""
    path = key_file(tmp_path, KEY.hex(), 0o644)
    with pytest.raises(SigningKeyError, match="mode 0644.*chmod 600") as error:
        load_signing_key(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (KEY.hex()[:-2], "62 characters, expected 64"),
        (KEY.hex() + "00", "66 characters, expected 64"),
        ("zz" + KEY.hex()[2:], "non-hex characters 'z'"),
        (" " + KEY.hex(), "65 characters"),
    ],
)
def test_malformed_key_files_are_refused(tmp_path, text, problem):
    """Wrong length or non-hex content names the file and the problem."""
    with pytest.raises(SigningKeyError, match=problem):
        load_signing_key(key_file(tmp_path, text))


def test_missing_key_file_is_a_signing_key_error(tmp_path):
    """A missing file is reported as such, naming it."""
    with pytest.raises(SigningKeyError, match="cannot read"):
        load_signing_key(tmp_path / "absent.hex")


def test_write_signing_key_creates_a_private_loadable_key(tmp_path):
    """write_signing_key makes a 0600 file that load_signing_key reads back."""
    path = tmp_path / "new.hex"
    key = write_signing_key(path)
    assert os.stat(path).st_mode & 0o777 == 0o600
    assert load_signing_key(path) == key and len(key) == 32
    with pytest.raises(SigningKeyError, match="exists already"):
        write_signing_key(path)
