"""The emulator as a MAVLink vehicle, over real UDP on 127.0.0.1."""

import math
import struct
import time

import pytest
from pymavlink import mavutil
from sitl_harness import GCS_COMPID, GCS_SYSID, sitl_client

from protocol.codec import Codec
from protocol.enums import (
    TYPE_MASK_ATTITUDE,
    AttitudeTargetMask,
    MavAutopilot,
    MavCmd,
    MavComponent,
    MavMessageId,
    MavParamType,
    MavProtocolCapability,
    MavResult,
    MavType,
)
from protocol.messages import (
    AttitudeTarget,
    AutopilotVersion,
    CommandAck,
    CommandLong,
    ExtendedSysState,
    FileTransferProtocol,
    Heartbeat,
    HomePosition,
    LocalPositionNed,
    MissionCount,
    MissionRequestList,
    Odometry,
    ParamRequestList,
    ParamSet,
    ParamValue,
    Ping,
    SetAttitudeTarget,
    StatusText,
    Timesync,
)
from protocol.modes import BaseMode, LandedState, Px4MainMode, mode_name
from protocol.signing import SigningConfig, write_signing_key

pytestmark = pytest.mark.flight
ARM, SET_MODE = MavCmd.COMPONENT_ARM_DISARM, MavCmd.DO_SET_MODE
SET_INTERVAL, REQUEST_MESSAGE = MavCmd.SET_MESSAGE_INTERVAL, MavCmd.REQUEST_MESSAGE
OFFBOARD = (BaseMode.CUSTOM_MODE_ENABLED, Px4MainMode.OFFBOARD)
"""DO_SET_MODE param1, param2 of PX4's OFFBOARD."""
ACCEPTED = MavResult.ACCEPTED
AUTOPILOT = MavComponent.AUTOPILOT
ATTITUDE = TYPE_MASK_ATTITUDE
"""Attitude + thrust, body rates ignored."""
LEVEL = (1.0, 0.0, 0.0, 0.0)


def setpoint(thrust=0.3, q=LEVEL, mask=ATTITUDE, target=1) -> SetAttitudeTarget:
    return SetAttitudeTarget(
        time_boot_ms=0, target_system=target, target_component=AUTOPILOT,
        type_mask=mask, q_ned_frd=q, thrust=thrust,
    )  # fmt: skip


def test_heartbeat_identity_and_streams():
    """A PX4 quadrotor heartbeat at 1 Hz and the telemetry streams a GCS needs."""
    with sitl_client() as c:
        got = c.pump(2.2)
    beats = [r for r in got if isinstance(r.message, Heartbeat)]
    assert 2 <= len(beats) <= 3
    hb = beats[0].message
    assert (beats[0].src_system, beats[0].src_component) == (1, AUTOPILOT)
    assert (hb.type, hb.autopilot) == (MavType.QUADROTOR, MavAutopilot.PX4)
    assert hb.base_mode & BaseMode.CUSTOM_MODE_ENABLED
    assert not hb.base_mode & BaseMode.SAFETY_ARMED
    assert mode_name(hb.custom_mode) == "AUTO.LOITER"
    names = {type(r.message).__name__ for r in got}
    assert names >= {
        "AttitudeQuaternion", "Attitude", "LocalPositionNed", "Odometry",
        "ExtendedSysState", "SysStatus", "BatteryStatus",
    }  # fmt: skip
    odo = [r for r in got if isinstance(r.message, Odometry)]
    assert all(r.src_component == MavComponent.VISUAL_INERTIAL_ODOMETRY for r in odo)
    assert len(odo) == pytest.approx(220, rel=0.15)  # 100 Hz mocap
    assert all(math.isnan(v) for v in odo[0].message.vel_frd)
    assert all(math.isnan(v) for v in odo[0].message.q_ned_frd)
    landed = [r.message for r in got if isinstance(r.message, ExtendedSysState)]
    assert landed[0].landed_state == LandedState.ON_GROUND


def test_commands_are_acked_to_the_requester():
    """Arm/disarm accepted, unknown command UNSUPPORTED, ACK addressed to us."""
    with sitl_client() as c:
        ack = c.command(ARM, 1.0)
        assert ack.result == ACCEPTED
        assert (ack.target_system, ack.target_component) == (GCS_SYSID, GCS_COMPID)
        c.wait_for(Heartbeat, lambda r: r.message.base_mode & BaseMode.SAFETY_ARMED)
        assert c.command(ARM, 0.0).result == ACCEPTED
        assert c.command(31000).result == MavResult.UNSUPPORTED  # WAYPOINT_USER_1
        ack = c.command(REQUEST_MESSAGE, MavMessageId.AUTOPILOT_VERSION)
        assert ack.result == ACCEPTED
        c.wait_for(
            AutopilotVersion,
            lambda r: r.message.capabilities & MavProtocolCapability.MAVLINK2,
        )
        ack = c.command(REQUEST_MESSAGE, MavMessageId.HOME_POSITION)
        assert ack.result == ACCEPTED
        c.wait_for(HomePosition)
        # nothing to report yet (no setpoint seen): DENIED, and the vehicle lives on
        ack = c.command(REQUEST_MESSAGE, MavMessageId.ATTITUDE_TARGET)
        assert ack.result == MavResult.DENIED
        assert c.command(ARM, 1.0).result == ACCEPTED
        assert c.process.poll() is None


def test_offboard_needs_setpoints_and_loss_triggers_land():
    """OFFBOARD refused without a stream, accepted with one; loss -> AUTO.LAND."""
    with sitl_client() as c:
        refused = c.command(SET_MODE, *OFFBOARD)
        assert refused.result == MavResult.TEMPORARILY_REJECTED
        c.wait_for(StatusText, lambda r: "Offboard" in r.message.text)
        stream = lambda: c.send(setpoint(0.75))  # noqa: E731
        c.stream_for(0.5, lambda: setpoint(0.75))
        ack = c.command(SET_INTERVAL, MavMessageId.HEARTBEAT, 20_000, during=stream)
        assert ack.result == ACCEPTED
        assert c.command(SET_MODE, *OFFBOARD, during=stream).result == ACCEPTED
        assert c.command(ARM, 1.0, during=stream).result == ACCEPTED
        c.wait_for(
            LocalPositionNed, lambda r: r.message.pos_ned[2] < -0.3, during=stream
        )
        last = time.monotonic()
        c.wait_for(Heartbeat, lambda r: mode_name(r.message.custom_mode) == "AUTO.LAND")
        assert 0.35 <= time.monotonic() - last <= 0.5
        assert "failsafe" in c.log()


@pytest.mark.parametrize(
    ("bad", "word"),
    [
        (setpoint(q=(math.nan, 0.0, 0.0, 0.0), thrust=0.71), "finite"),
        (setpoint(q=(0.9, 0.0, 0.0, 0.0), thrust=0.72), "unit"),
        (setpoint(thrust=1.5), "thrust"),
        (setpoint(mask=AttitudeTargetMask.THRUST_BODY_SET, thrust=0.74), "type_mask"),
        (setpoint(mask=AttitudeTargetMask.ATTITUDE_IGNORE, thrust=0.75), "type_mask"),
    ],
)
def test_bad_setpoints_are_rejected_and_never_applied(bad, word):
    """Each bad setpoint gets a STATUSTEXT naming the field; the target stays."""
    with sitl_client() as c:
        c.send(setpoint(0.3))
        c.wait_for(AttitudeTarget, lambda r: r.message.thrust == pytest.approx(0.3))
        c.send(bad)
        first = c.wait_for(StatusText, lambda r: "rejected" in r.message.text).message
        rest = [r.message for r in c.pump(0.2) if isinstance(r.message, StatusText)]
        text = first.text + "".join(m.text for m in rest if m.id == first.id)
        assert word in text
        reports = [
            r.message.thrust
            for r in c.pump(0.4)
            if isinstance(r.message, AttitudeTarget)
        ]
        assert reports and all(t == pytest.approx(0.3) for t in reports)


def test_setpoint_for_another_system_is_ignored():
    """A setpoint addressed to sysid 7 neither applies nor raises a STATUSTEXT."""
    with sitl_client() as c:
        c.send(setpoint(0.3))
        c.wait_for(AttitudeTarget, lambda r: r.message.thrust == pytest.approx(0.3))
        c.send(setpoint(0.9, target=7))
        got = c.pump(0.4)
        assert not [r for r in got if isinstance(r.message, StatusText)]
        thrusts = [
            r.message.thrust for r in got if isinstance(r.message, AttitudeTarget)
        ]
        assert thrusts and all(t == pytest.approx(0.3) for t in thrusts)


def test_ping_timesync_params_missions_and_ftp():
    """The housekeeping a ground station relies on, each answered correctly."""
    with sitl_client() as c:
        c.send(Ping(time_usec=123, seq=7))
        pong = c.wait_for(Ping).message
        assert (pong.time_usec, pong.seq, pong.target_system) == (123, 7, 245)
        c.send(Timesync(tc1=0, ts1=555))
        ts = c.wait_for(Timesync, lambda r: r.message.ts1 == 555).message
        assert ts.tc1 > 0
        c.send(ParamRequestList(target_system=1, target_component=AUTOPILOT))
        first = c.wait_for(ParamValue).message
        values = [first] + [
            r.message for r in c.pump(0.5) if isinstance(r.message, ParamValue)
        ]
        assert len({v.param_id for v in values}) == first.param_count
        assert {"RATE_ROLL_KP", "ATT_ROLL_KP", "CF_MASS", "COM_OF_LOSS_T"} <= {
            v.param_id for v in values
        }
        c.send(ParamSet(target_system=1, target_component=AUTOPILOT,
                        param_id="COM_OF_LOSS_T", param_value=0.3,
                        param_type=MavParamType.REAL32))  # fmt: skip
        echo = c.wait_for(ParamValue, lambda r: r.message.param_id == "COM_OF_LOSS_T")
        assert echo.message.param_value == pytest.approx(0.3)
        c.send(ParamSet(target_system=1, target_component=AUTOPILOT,
                        param_id="CF_MASS", param_value=1.0,
                        param_type=MavParamType.REAL32))  # fmt: skip
        echo = c.wait_for(ParamValue, lambda r: r.message.param_id == "CF_MASS")
        assert echo.message.param_value == pytest.approx(0.029)
        c.send(MissionRequestList(target_system=1, target_component=AUTOPILOT))
        assert c.wait_for(MissionCount).message.count == 0
        request = struct.pack("<HBBBBBBI", 4, 0, 4, 0, 0, 0, 0, 0).ljust(251, b"\0")
        c.send(FileTransferProtocol(target_system=1, target_component=AUTOPILOT,
                                    payload=request))  # fmt: skip
        nak = c.wait_for(FileTransferProtocol).message.payload
        seq, _, opcode, size, req_opcode = struct.unpack_from("<HBBBB", nak)
        assert (seq, opcode, req_opcode, nak[12]) == (5, 129, 4, 10)


def test_accelerated_clock_stamps_vehicle_time():
    """At 5x, vehicle timestamps advance about 5 s per wall second."""
    with sitl_client(speed=5.0) as c:
        got = [r for r in c.pump(1.0) if isinstance(r.message, LocalPositionNed)]
    stamps = [r.message.time_boot_ms for r in got]
    assert (stamps[-1] - stamps[0]) / 1000 == pytest.approx(5.0, rel=0.15)


def test_disarmed_vehicle_ignores_thrust_and_ack_denies_disarm_in_air():
    """Setpoints do not spin a disarmed vehicle; disarm in the air is DENIED."""
    with sitl_client() as c:
        stream = lambda: c.send(setpoint(0.8))  # noqa: E731
        c.pump(0.3)
        got = [
            r.message for r in c.pump(0.5) if isinstance(r.message, LocalPositionNed)
        ]
        assert got and all(abs(m.pos_ned[2]) < 1e-6 for m in got)
        c.stream_for(0.5, lambda: setpoint(0.8))
        got = [
            r.message for r in c.pump(0.2) if isinstance(r.message, LocalPositionNed)
        ]
        assert got and all(abs(m.pos_ned[2]) < 1e-6 for m in got)  # no climb
        c.stream_for(0.2, lambda: setpoint(0.8))
        assert c.command(SET_MODE, *OFFBOARD, during=stream).result == ACCEPTED
        assert c.command(ARM, 1.0, during=stream).result == ACCEPTED
        c.wait_for(
            LocalPositionNed, lambda r: r.message.pos_ned[2] < -0.2, during=stream
        )
        ack = c.command(ARM, 0.0, during=stream)
        assert ack.result == MavResult.DENIED  # in the air
        assert isinstance(ack, CommandAck)


def test_sigterm_exits_cleanly_and_the_tlog_reads_back(tmp_path):
    """SIGTERM ends the SITL with status 0; its tlog holds both directions."""
    tlog = tmp_path / "vehicle.tlog"
    with sitl_client("--tlog", str(tlog)) as c:
        assert c.command(ARM, 1.0).result == ACCEPTED
        c.pump(0.3)
        c.process.terminate()
        assert c.process.wait(timeout=5) == 0
    log = mavutil.mavlink_connection(str(tlog))
    types = set()
    while (msg := log.recv_match()) is not None:
        types.add(msg.get_type())
    log.close()
    assert {"HEARTBEAT", "COMMAND_LONG", "COMMAND_ACK", "ATTITUDE_QUATERNION"} <= types


def test_signed_vehicle_refuses_unsigned_commands(tmp_path):
    """With a key, unsigned commands get no answer; signed ones are acked."""
    key_file = tmp_path / "key.hex"
    key = write_signing_key(key_file)
    with sitl_client("--signing-key", str(key_file)) as c:
        arm = CommandLong(
            target_system=1, target_component=AUTOPILOT, command=ARM, param1=1
        )
        c.send(arm)
        got = c.pump(0.5)
        assert got and not [r for r in got if isinstance(r.message, CommandAck)]
        assert all(r.raw[2] & 0x01 for r in got)  # its frames carry signatures
        c.link.codec = Codec(GCS_SYSID, GCS_COMPID, SigningConfig(key=key))
        assert c.command(ARM, 1.0).result == ACCEPTED
