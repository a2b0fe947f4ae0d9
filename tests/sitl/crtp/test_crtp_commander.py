"""Setpoints over CRTP reach the vehicle's commander, the MAVLink bridge's path."""

import math
import struct

import pytest

from protocol.crtp.payloads import Rpyt, encode_rpyt
from protocol.quaternion import q_from_euler_zyx
from sitl.firmware.commander import CommanderState, LegacySetpoint
from sitl.px4.setpoint_bridge import AttitudeTarget, legacy_setpoint

HOVER_PLUS = 45000
"""Counts: more than the 29 g cf21's hover command (about 38 200)."""


def setpoint(server, roll=0.0, pitch=0.0, yaw_rate=0.0, thrust=0, now=0.0):
    """What cflib's send_setpoint(roll, pitch, yaw_rate, thrust) sends."""
    return server.handle(
        b"\x3c" + encode_rpyt(Rpyt(roll, -pitch, yaw_rate, thrust)), now
    )


def fly(server, vehicle, thrust: int, seconds: float) -> None:
    """Stream ``thrust`` at 100 Hz for ``seconds`` of vehicle time."""
    for _ in range(round(seconds * 100)):
        setpoint(server, thrust=thrust, now=vehicle.t)
        vehicle.step(10)


def test_unlock_with_zero_then_hover_thrust_climbs(server, vehicle):
    fly(server, vehicle, HOVER_PLUS, 0.3)
    assert vehicle.thrust_locked and vehicle.position_world[2] == 0.0  # locked at boot
    assert max(vehicle.motor_commands) == 0
    setpoint(server)  # send_setpoint(0, 0, 0, 0): releases the lock
    fly(server, vehicle, HOVER_PLUS, 1.0)
    assert not vehicle.thrust_locked and vehicle.position_world[2] > 0.2
    assert vehicle.commander_state is CommanderState.FLYING
    assert server.setpoints == 131 and server.rejected == {}


def test_below_1000_is_motors_off(server, vehicle):
    setpoint(server)
    fly(server, vehicle, 999, 0.2)
    assert vehicle.motor_commands == (0, 0, 0, 0)


def test_the_firmware_watchdog_levels_out_then_locks(server, vehicle):
    setpoint(server)
    fly(server, vehicle, HOVER_PLUS, 0.5)
    vehicle.step(600)  # nothing for 0.6 s
    assert vehicle.commander_state is CommanderState.LEVEL_OUT
    vehicle.step(1500)  # 2.1 s
    assert vehicle.commander_state is CommanderState.LOCKED
    assert vehicle.motor_commands == (0, 0, 0, 0)
    fly(server, vehicle, HOVER_PLUS, 0.2)  # locked until reboot
    assert vehicle.motor_commands == (0, 0, 0, 0)


def test_one_mapping_crtp_and_mavlink_give_the_commander_the_same_packet(
    server, vehicle
):
    roll, pitch = math.radians(5.0), math.radians(-3.0)  # NED: nose down 3 deg
    q = q_from_euler_zyx(roll, pitch, 0.0)
    target = AttitudeTarget(q, (0.0, 0.0, math.radians(10.0)), 0.6, 3)
    via_mavlink = legacy_setpoint(target, 0.0)
    # a cflib user flies nose down with pitch +3 (cflib negates it on the wire)
    setpoint(server, roll=5.0, pitch=3.0, yaw_rate=10.0, thrust=36000)
    got = vehicle.last_setpoint
    assert got.thrust == via_mavlink.thrust == 36000
    assert (got.roll_deg, got.pitch_deg, got.yaw_rate_deg_s) == pytest.approx(
        (via_mavlink.roll_deg, via_mavlink.pitch_deg, via_mavlink.yaw_rate_deg_s),
        abs=1e-5,
    )
    assert got.pitch_deg == pytest.approx(-3.0, abs=1e-5)  # the firmware's: nose up > 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_setpoints_never_reach_the_commander(server, vehicle, bad):
    setpoint(server)
    before = vehicle.last_setpoint
    for k in range(3):
        fields = [0.0, 0.0, 0.0]
        fields[k] = bad
        raw = struct.pack("<fffH", *fields, HOVER_PLUS)
        assert server.handle(b"\x3c" + raw, 0.0) == []
    assert server.handle(b"\x3c" + bytes(13), 0.0) == []  # short
    assert server.handle(b"\x3d" + bytes(14), 0.0) == []  # channel 1
    assert vehicle.last_setpoint is before
    assert server.rejected == {
        "crtp_setpoint": 3, "crtp_malformed": 1, "crtp_unknown_channel": 1,
    }  # fmt: skip


def test_generic_stop_cuts_the_motors_other_types_are_refused(server, vehicle):
    setpoint(server)
    fly(server, vehicle, HOVER_PLUS, 0.3)
    assert server.handle(b"\x7c" + bytes([7]) + bytes(16), vehicle.t) == []  # position
    assert vehicle.last_setpoint.thrust == HOVER_PLUS
    assert server.handle(b"\x7d\x00" + struct.pack("<I", 100), vehicle.t) == []
    assert server.handle(b"\x7c\x00", vehicle.t) == []  # send_stop_setpoint
    assert vehicle.last_setpoint == LegacySetpoint(0.0, 0.0, 0.0, 0)
    vehicle.step(10)
    assert vehicle.motor_commands == (0, 0, 0, 0)
    assert server.rejected == {"crtp_unsupported": 1}
