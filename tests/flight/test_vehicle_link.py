"""What the runner says to a vehicle, read by a real vehicle-side link on loopback.

A `VehicleLink` listens (``udpin:127.0.0.1:0``) as the runner does; the
vehicle's side is a plain `protocol.link.UdpLink` sending to it, so every
frame goes through the real codec both ways.
"""

import dataclasses
from collections.abc import Iterator

import numpy as np
import pytest
from pymavlink import mavutil

from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_link import (
    OWN_COMPID,
    OWN_SYSID,
    SET_MODE_OFFBOARD,
    VehicleLink,
)
from offboard.guidance.step import Setpoint
from protocol.codec import Codec, Received
from protocol.enums import (
    TYPE_MASK_YAW_RATE,
    MavAutopilot,
    MavCmd,
    MavComponent,
    MavType,
)
from protocol.link import UdpLink
from protocol.messages import (
    Attitude,
    CommandLong,
    Heartbeat,
    SetAttitudeTarget,
)
from protocol.modes import BaseMode, MavState, Px4MainMode, px4_custom_mode
from protocol.signing import SigningConfig, write_signing_key

AUTOPILOT = MavComponent.AUTOPILOT
OFFBOARD_ARMED = Heartbeat(
    type=MavType.QUADROTOR,
    autopilot=MavAutopilot.PX4,
    base_mode=BaseMode.CUSTOM_MODE_ENABLED | BaseMode.SAFETY_ARMED,
    custom_mode=px4_custom_mode(Px4MainMode.OFFBOARD),
    system_status=MavState.ACTIVE,
)


def vehicle_side(runner: VehicleLink, codec: Codec | None = None) -> UdpLink:
    port = runner.link.local_address[1]
    return UdpLink(f"udpout:127.0.0.1:{port}", codec or Codec(1, AUTOPILOT))


@pytest.fixture()
def linked(tmp_path) -> Iterator[tuple[VehicleLink, UdpLink]]:
    """The runner's link to vehicle 1 (tlog in tmp_path), the vehicle heard once."""
    runner = VehicleLink("udpin:127.0.0.1:0", 1, Rejections(),
                         tlog=tmp_path / "runner.tlog")  # fmt: skip
    vehicle = vehicle_side(runner)
    try:
        vehicle.send(OFFBOARD_ARMED)
        _receive_until(runner, lambda: runner.state.armed)
        yield runner, vehicle
    finally:
        runner.close()
        vehicle.close()


def _receive_until(runner: VehicleLink, done, tries: int = 50) -> None:
    for _ in range(tries):
        runner.receive(0.02)
        if done():
            return
    raise AssertionError("the runner heard nothing")


def _heard(vehicle: UdpLink, kind, n: int = 1) -> list[Received]:
    got: list[Received] = []
    for _ in range(50):
        got += [r for r in vehicle.recv(0.02) if isinstance(r.message, kind)]
        if len(got) >= n:
            return got
    raise AssertionError(f"the vehicle heard {len(got)} {kind}, not {n}")


def setpoint(thrust: float = 0.62, yaw_rate: float = 0.25) -> Setpoint:
    return Setpoint(
        q_ned_frd=np.array([0.9, 0.1, -0.2, 0.3742]),
        thrust=thrust,
        type_mask=TYPE_MASK_YAW_RATE,
        body_yaw_rate_frd=yaw_rate,
        u_world=np.array([0.0, 0.0, 9.81]),
        e_pos=np.zeros(3),
        saturated=False,
    )


def test_the_vehicles_telemetry_builds_the_state(linked):
    runner, vehicle = linked
    assert runner.state.armed and runner.state.mode == "OFFBOARD"
    vehicle.send(Attitude(time_boot_ms=12_340, roll=0.0, pitch=0.0, yaw=0.3))
    _receive_until(runner, lambda: runner.state.last_telemetry_t is not None)
    assert runner.state.last_telemetry_t == pytest.approx(12.34)
    assert runner.state.clock.synced


def test_a_setpoint_goes_out_as_set_attitude_target(linked):
    runner, vehicle = linked
    runner.send_setpoint(12.3456, setpoint())
    [rx] = _heard(vehicle, SetAttitudeTarget)
    sp: SetAttitudeTarget = rx.message
    assert (rx.src_system, rx.src_component) == (OWN_SYSID, OWN_COMPID)
    assert sp.time_boot_ms == 12345  # vehicle ms, truncated
    assert (sp.target_system, sp.target_component) == (1, AUTOPILOT)
    assert sp.type_mask == TYPE_MASK_YAW_RATE
    np.testing.assert_allclose(sp.q_ned_frd, [0.9, 0.1, -0.2, 0.3742], rtol=1e-6)
    assert sp.thrust == pytest.approx(0.62, rel=1e-6)
    np.testing.assert_allclose(sp.rates_frd, [0.0, 0.0, 0.25], rtol=1e-6)


def test_commands_carry_their_params_in_order(linked):
    runner, vehicle = linked
    runner.send_command(MavCmd.DO_SET_MODE, SET_MODE_OFFBOARD)
    runner.send_command(MavCmd.COMPONENT_ARM_DISARM, (1.0,))
    first, second = (r.message for r in _heard(vehicle, CommandLong, 2))
    assert first.command == MavCmd.DO_SET_MODE
    assert (first.param1, first.param2, first.param3) == (1.0, 6.0, 0.0)
    assert (first.target_system, first.target_component) == (1, AUTOPILOT)
    assert second.command == MavCmd.COMPONENT_ARM_DISARM and second.param1 == 1.0


def test_the_heartbeat_goes_out_once_a_vehicle_second(linked):
    runner, vehicle = linked
    for t in (10.0, 10.5, 10.99, 11.0, 11.2):
        runner.heartbeat(t)
    beats = _heard(vehicle, Heartbeat, 2)
    assert len(beats + vehicle.recv(0.1)) == 2  # at 10.0 and 11.0 only
    beat = beats[0].message
    assert beat.type == MavType.ONBOARD_CONTROLLER
    assert beat.autopilot == MavAutopilot.INVALID
    assert beat.system_status == MavState.ACTIVE


def test_rejected_counts_what_the_codec_and_the_state_refused(linked):
    runner, vehicle = linked
    vehicle.send_raw(b"\x00" * 12)  # no frame at all
    vehicle.send(Attitude(time_boot_ms=5000, roll=float("nan"), pitch=0.0, yaw=0.0))
    _receive_until(runner, lambda: runner.rejections.total > 0)
    for _ in range(5):
        runner.receive(0.02)
    rejected = runner.rejected()
    assert list(rejected) == ["decode", "input"]
    assert sum(rejected["decode"].values()) >= 1
    assert rejected["input"] == {"non_finite:ATTITUDE": 1}


def test_a_pinned_runner_hears_its_vehicle_only(linked):
    runner, vehicle = linked
    runner.pin_vehicle()
    with vehicle_side(runner) as stranger:  # the same system id, another port
        stranger.send(Attitude(time_boot_ms=9000, roll=0.0, pitch=0.0, yaw=0.0))
        vehicle.send(Attitude(time_boot_ms=4000, roll=0.0, pitch=0.0, yaw=0.0))
        _receive_until(runner, lambda: runner.state.last_telemetry_t is not None)
        for _ in range(5):
            runner.receive(0.02)
    assert runner.state.last_telemetry_t == pytest.approx(4.0)
    assert runner.link.peer == vehicle.local_address


def test_the_tlog_holds_both_directions(linked, tmp_path):
    runner, vehicle = linked
    runner.send_setpoint(1.0, setpoint())
    _heard(vehicle, SetAttitudeTarget)
    runner.close()
    log = mavutil.mavlink_connection(str(tmp_path / "runner.tlog"), dialect="common")
    found = []
    while (msg := log.recv_match()) is not None:
        found.append((msg.get_type(), msg.get_srcSystem()))
    log.close()
    assert found == [("HEARTBEAT", 1), ("SET_ATTITUDE_TARGET", OWN_SYSID)]


def test_a_signing_runner_signs_everything_and_hears_only_signed_frames(tmp_path):
    key_file = tmp_path / "key.hex"
    key = write_signing_key(key_file)
    runner = VehicleLink("udpin:127.0.0.1:0", 1, Rejections(), signing_key=key_file)
    signed = Codec(1, AUTOPILOT, SigningConfig(key=key))
    try:
        with vehicle_side(runner, signed) as vehicle, vehicle_side(runner) as plain:
            vehicle.send(OFFBOARD_ARMED)
            _receive_until(runner, lambda: runner.state.armed)
            plain.send(dataclasses.replace(OFFBOARD_ARMED, base_mode=0))  # disarmed?
            _receive_until(runner, lambda: runner.link.codec.rejected["unsigned"])
            runner.send_setpoint(2.0, setpoint())
            runner.send_heartbeat()
            got = _heard(vehicle, SetAttitudeTarget | Heartbeat, 2)
    finally:
        runner.close()
    assert {type(r.message) for r in got} == {SetAttitudeTarget, Heartbeat}
    assert all(r.signed and r.raw[0] == 0xFD and r.raw[2] & 0x01 for r in got)
    assert runner.state.armed  # the unsigned heartbeat changed nothing
