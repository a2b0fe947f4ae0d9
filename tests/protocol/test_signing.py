"""MAVLink 2 signing end to end: refusals per message kind, a signed flight, keys.

The SITL runs with ``--signing-key``; every kind of command and setpoint
is sent unsigned, signed with another key, and (for the commands) as
MAVLink 1, which cannot be signed. None may have any effect and each must
be counted; then the same vehicle obeys the right key, and flies the
signed runner.
"""

import os
import re
import time

import pytest
from fly_harness import sitl_and_runner
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink2
from sitl_harness import GCS_COMPID, GCS_SYSID, sitl_client

from offboard.cli.main import main as offboard_main
from protocol.codec import Codec
from protocol.enums import TYPE_MASK_ATTITUDE, MavCmd, MavFrame, MavParamType, MavResult
from protocol.messages import (
    AttitudeTarget,
    CommandAck,
    CommandInt,
    CommandLong,
    Heartbeat,
    Message,
    ParamRequestRead,
    ParamSet,
    ParamValue,
    Ping,
    SetAttitudeTarget,
    StatusText,
)
from protocol.modes import BaseMode, Px4AutoSubMode, Px4MainMode, mode_name
from protocol.signing import SigningConfig, write_signing_key
from sitl.cli import main as sitl_main

pytestmark = pytest.mark.timeout(90)
ARM, SET_MODE, LAND = MavCmd.COMPONENT_ARM_DISARM, MavCmd.DO_SET_MODE, MavCmd.NAV_LAND
CUSTOM = float(BaseMode.CUSTOM_MODE_ENABLED)
OFFBOARD = (CUSTOM, float(Px4MainMode.OFFBOARD), 0.0)  # param1..3 of DO_SET_MODE
AUTO_LAND = (CUSTOM, float(Px4MainMode.AUTO), float(Px4AutoSubMode.LAND))


def attacks() -> dict[str, Message]:
    """One message of every kind that would change the vehicle if obeyed."""
    cmd = {"target_system": 1, "target_component": 1}
    return {
        "arm": CommandLong(**cmd, command=ARM, param1=1.0),
        "arm_int": CommandInt(**cmd, frame=mavlink2.MAV_FRAME_GLOBAL, command=ARM,
                              param1=1.0),
        "set_mode_land": CommandLong(**cmd, command=SET_MODE, param1=AUTO_LAND[0],
                                     param2=AUTO_LAND[1], param3=AUTO_LAND[2]),
        "setpoint": SetAttitudeTarget(**cmd, time_boot_ms=0,
                                      type_mask=TYPE_MASK_ATTITUDE,
                                      q_ned_frd=(1.0, 0.0, 0.0, 0.0), thrust=0.3),
        "param_set": ParamSet(**cmd, param_id="COM_OF_LOSS_T", param_value=2.0,
                              param_type=MavParamType.REAL32),
        "ping": Ping(time_usec=1, seq=1, target_system=0, target_component=0),
    }  # fmt: skip


def position_target_frame() -> bytes:
    """An unsigned SET_POSITION_TARGET_LOCAL_NED (outside our subset) via pymavlink."""
    mav = mavlink2.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
    msg = mavlink2.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, MavFrame.LOCAL_NED, 0b110111111000, 0, 0, -1, 0, 0, 0, 0, 0, 0, 0, 0
    )
    return bytes(msg.pack(mav))


def mavlink1(frame_v2_msg: CommandLong) -> bytes:
    """The same COMMAND_LONG as a MAVLink 1 frame (v1 cannot carry a signature)."""
    mav = mavlink2.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
    mav.WIRE_PROTOCOL_VERSION = "1.0"
    m = frame_v2_msg
    pmsg = mavlink2.MAVLink_command_long_message(
        1, 1, m.command, 0, m.param1, m.param2, m.param3, 0, 0, 0, 0
    )
    return bytes(pmsg.pack(mav, force_mavlink1=True))


def counts_in(log: str) -> dict[str, int]:
    line = re.search(r"rejected: (.*)", log.splitlines()[-1])
    assert line, log
    return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", line.group(1))}


@pytest.mark.flight
def test_signed_vehicle_ignores_every_unsigned_or_foreign_command(tmp_path):
    """Unsigned, wrong key, MAVLink 1: no ACK, no reply, no effect; all counted."""
    key_file, other_file = tmp_path / "key.hex", tmp_path / "other.hex"
    key, other = write_signing_key(key_file), write_signing_key(other_file)
    signed = Codec(GCS_SYSID, GCS_COMPID, SigningConfig(key=key))
    with sitl_client("--signing-key", str(key_file)) as c:
        sent = 0
        foreign = Codec(GCS_SYSID, GCS_COMPID, SigningConfig(key=other))
        for codec in (Codec(GCS_SYSID, GCS_COMPID), foreign):
            c.link.codec = codec
            for _ in range(20):  # 0.2 s of each: a setpoint stream, repeated commands
                for msg in attacks().values():
                    c.send(msg)
                    sent += 1
                c.pump(0.01)
        c.link.send_raw(position_target_frame())
        c.link.send_raw(mavlink1(attacks()["arm"]))
        sent += 2
        got = c.pump(0.5)
        c.link.codec = signed
        hb = c.wait_for(Heartbeat).message
        c.send(ParamRequestRead(target_system=1, target_component=1,
                                param_id="COM_OF_LOSS_T", param_index=-1))  # fmt: skip
        loss_t = c.wait_for(ParamValue).message.param_value
        offboard = c.command(SET_MODE, *OFFBOARD)
        armed = c.command(ARM, 1.0)
        texts = [r.message.text for r in c.seen if isinstance(r.message, StatusText)]
        c.process.terminate()
        assert c.process.wait(timeout=5) == 0
        counts = counts_in(c.log())
    answers = (CommandAck, Ping, ParamValue, AttitudeTarget)
    assert not [r for r in got if isinstance(r.message, answers)]
    assert all(r.raw[2] & 0x01 for r in c.seen)  # everything it sent is signed
    assert not hb.base_mode & BaseMode.SAFETY_ARMED
    assert mode_name(hb.custom_mode) == "AUTO.LOITER"  # not AUTO.LAND
    assert loss_t == pytest.approx(0.4)  # not 2.0
    assert offboard.result == MavResult.TEMPORARILY_REJECTED  # no setpoint accepted
    assert armed.result == MavResult.ACCEPTED  # the right key still commands it
    assert counts["unsigned"] >= len(attacks()) * 20 + 2
    assert counts["bad_signature"] >= len(attacks()) * 20
    assert any(t.startswith("rejected unsigned") for t in texts)  # told once
    print(f"signing: {sent} forged frames; vehicle counted {counts}")


@pytest.mark.flight
def test_signed_runner_flies_the_signed_vehicle(tmp_path):
    """Both sides with the key: the runner takes off and lands; all traffic signed."""
    key_file, tlog = tmp_path / "key.hex", tmp_path / "sitl.tlog"
    write_signing_key(key_file)
    args = ("--signing-key", str(key_file), "--tlog", str(tlog))
    with sitl_and_runner("table_4_2", *args, signing_key=key_file) as flight:
        thread, out = flight.run_in_thread()
        deadline = time.monotonic() + 60
        while not any(" s mission " in line for line in flight.log):
            time.sleep(0.01)
            assert thread.is_alive() and time.monotonic() < deadline
        flight.runner.stop.set()  # a short flight: land from the mission's start
        thread.join(timeout=40)
        flight.sitl.terminate()
        flight.sitl.wait(timeout=5)
    assert out["outcome"] == "interrupted", out["reason"]
    assert "landed and disarmed" in out["reason"]
    log = mavutil.mavlink_connection(str(tlog))
    frames = signed = 0
    kinds = set()
    while (msg := log.recv_match()) is not None:
        frames += 1
        signed += _raw_signed(msg)
        kinds.add(msg.get_type())
    log.close()
    assert {"SET_ATTITUDE_TARGET", "COMMAND_LONG", "COMMAND_ACK"} <= kinds
    assert frames > 500 and signed == frames


def _raw_signed(msg) -> bool:
    buf = msg.get_msgbuf()
    return buf[0] == 0xFD and bool(buf[2] & 0x01)


@pytest.mark.parametrize(
    "content, mode, problem",
    [
        ("ab" * 32 + "\n", 0o644, "mode 0644 lets group or others"),
        ("ab" * 32 + "\n", 0o640, "mode 0640 lets group or others"),
        ("ab" * 16 + "\n", 0o600, "holds 32 characters, expected 64 hex"),
        ("zz" * 32 + "\n", 0o600, "contains non-hex characters"),
    ],
)
def test_bad_key_files_are_refused_by_both_commands(
    tmp_path, capsys, content, mode, problem
):
    """``python -m sitl`` and ``offboard fly`` both exit 2 naming the problem."""
    key_file = tmp_path / "key.hex"
    key_file.write_text(content)
    os.chmod(key_file, mode)
    assert sitl_main(["--signing-key", str(key_file), "--duration", "0"]) == 2
    err = capsys.readouterr().err
    assert f"signing key file {key_file}: {problem}" in err
    code = offboard_main(["fly", "table_4_2", "--connect", "udpin:127.0.0.1:0",
                          "--signing-key", str(key_file)])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert f"signing key file {key_file}: {problem}" in err


def test_missing_key_file_is_refused(tmp_path, capsys):
    """A key file that does not exist: a clear error, not a traceback."""
    missing = tmp_path / "nope.hex"
    assert sitl_main(["--signing-key", str(missing), "--duration", "0"]) == 2
    assert f"signing key file {missing}: cannot read it" in capsys.readouterr().err
