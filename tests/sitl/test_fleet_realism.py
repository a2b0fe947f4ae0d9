"""A fleet flies the realism of a lone vehicle: same flags, own noise, own cell.

Construction (every vehicle gets the effects, its own seeded IMU, its own
battery, the lab latencies), the fleet stepped by hand with real MAVLink
over real UDP (the loaded vehicle's BATTERY_STATUS sags, the idle one's
does not; ATTITUDE_QUATERNION is the estimate, not the truth), and the
``sitl --vehicles 2`` process on loopback with ``--realistic`` and
``--ideal`` (flight tier).
"""

from __future__ import annotations

import math
import tempfile
import time

import pytest
from sitl_harness import GCS_COMPID, GCS_SYSID

from offboard.demo.sitl_process import start_sitl, stop_sitl
from protocol.codec import Codec, Received
from protocol.enums import TYPE_MASK_ATTITUDE, MavCmd, MavComponent, MavResult
from protocol.frames import q_ned_frd_from_q_world_flu
from protocol.link import UdpLink
from protocol.messages import (
    AttitudeQuaternion,
    BatteryStatus,
    CommandAck,
    CommandLong,
    SetAttitudeTarget,
)
from protocol.modes import BaseMode, Px4MainMode
from sitl.cli import build_parser, config_from_args, main
from sitl.fleet import Fleet, FleetConfig, FleetVehicle
from sitl.fleet_cli import fleet_config_from_args
from sitl.link.impaired_link import ImpairedLink
from sitl.physics.battery import open_circuit_v
from sitl.physics.realism import ENV_VARIABLE, Realism
from sitl.profile import load_profile

pytestmark = pytest.mark.timeout(60)
GCS = Codec(GCS_SYSID, GCS_COMPID)
FLEET = ["--vehicles", "2", "--start", *"0 0 0 1 0 0".split(), "--duration", "0"]
REALISM_FLAGS = [[], ["--realistic"], ["--ideal"], ["--realism", "battery,drag"],
                 ["--realism", "estimator", "--battery-soc", "0.4"]]  # fmt: skip


@pytest.mark.parametrize("flags", REALISM_FLAGS)
@pytest.mark.parametrize("env", [None, "realistic", "thrust,latency"])
def test_a_fleet_takes_the_realism_of_one_vehicle(flags, env, monkeypatch):
    """Same flags, same ``$SITL_REALISM`` default: the fleet's = a lone vehicle's."""
    if env is None:
        monkeypatch.delenv(ENV_VARIABLE, raising=False)
    else:
        monkeypatch.setenv(ENV_VARIABLE, env)
    one = config_from_args(build_parser().parse_args(flags))
    fleet = fleet_config_from_args(build_parser().parse_args(FLEET + flags))
    assert fleet.realism == one.realism
    assert fleet.battery_soc == one.battery_soc


def test_a_fleet_refuses_a_bad_charge(capsys):
    assert main([*FLEET, "--realism", "battery", "--battery-soc", "1.5"]) == 2
    assert "battery state of charge = 1.5: expected 0 ... 1" in capsys.readouterr().err


def specs(clients: list[UdpLink], starts) -> tuple[FleetVehicle, ...]:
    return tuple(
        FleetVehicle(k + 1, start, f"udpout:127.0.0.1:{c.local_address[1]}", profile)
        for k, (c, (start, profile)) in enumerate(zip(clients, starts, strict=True))
    )


STARTS = [((0.0, 0.0, 1.0), "cf21"), ((1.0, 0.0, 0.0), "cf1-2014"),
          ((2.0, 0.0, 0.0), "cf21")]  # fmt: skip


@pytest.mark.parametrize("one_link", [False, True])
def test_every_vehicle_has_the_effects_its_own_noise_and_cell(one_link):
    clients = [UdpLink("udpin:127.0.0.1:0", GCS) for _ in STARTS]
    config = FleetConfig(specs(clients, STARTS), one_link=one_link, seed=7,
                         realism=Realism.realistic(), battery_soc=0.6)  # fmt: skip
    fleet = Fleet(config)
    try:
        vehicles = [m.vehicle for m in fleet.members]
        assert all(v.realism == Realism.realistic() for v in vehicles)
        biases = {v._imu.gyro_bias for v in vehicles}
        assert len(biases) == len(vehicles)  # each its own seeded IMU
        assert len({id(v._battery) for v in vehicles}) == len(vehicles)
        assert all(v.battery_remaining == 0.6 for v in vehicles)
        for m in fleet.members:
            lab = m.vehicle.profile.realism.lab
            assert m.mocap.config.latency_s == lab.mocap_latency_s
            assert isinstance(m.link, ImpairedLink)
            assert m.link.impairment.latency_s == lab.link_latency_s
        assert len(fleet.links) == (1 if one_link else len(STARTS))
    finally:
        fleet.close()
    ideal = Fleet(FleetConfig(config.vehicles, one_link=one_link, seed=7))
    try:
        for m in ideal.members:
            assert m.vehicle.realism == Realism() and m.vehicle._imu is None
            assert m.vehicle.battery_voltage_v is None
            assert m.mocap.config.latency_s == 0.0
            assert not isinstance(m.link, ImpairedLink)
    finally:
        ideal.close()
        for c in clients:
            c.close()


def received(links: list[UdpLink], fleet: Fleet, seconds: float) -> list[list]:
    """Advance the fleet ``seconds`` of vehicle time; what each link received."""
    got: list[list[Received]] = [[] for _ in links]
    end = fleet.t + seconds
    while fleet.t < end - 1e-9:
        fleet.advance(min(end, fleet.t + 0.02))
        fleet.poll(0.0)  # releases what the lab latency held back
        for k, link in enumerate(links):
            got[k] += link.recv(0.0)
    time.sleep(0.05)
    fleet.poll(0.0)
    for k, link in enumerate(links):
        got[k] += link.recv(0.05)
    return got


def last(got: list[Received], kind: type):
    found = [r.message for r in got if isinstance(r.message, kind)]
    assert found, f"no {kind.__name__}"
    return found[-1]


def angle_between(q1, q2) -> float:
    """The rotation angle between two unit quaternions, rad.

    From the chord, ``|q1 - q2| = 2 sin(angle / 4)`` (well conditioned near 0,
    unlike the arc cosine of the dot product), q2 signed to q1's hemisphere.
    """
    sign = 1.0 if sum(a * b for a, b in zip(q1, q2, strict=True)) >= 0 else -1.0
    chord = math.sqrt(sum((a - sign * b) ** 2 for a, b in zip(q1, q2, strict=True)))
    return 4.0 * math.asin(min(1.0, chord / 2.0))


@pytest.mark.parametrize("realism", [Realism.realistic(), Realism.ideal()])
def test_over_mavlink_the_loaded_vehicle_sags_and_attitude_is_estimated(realism):
    """Vehicle 1 hovers in HOLD at 1 m, 2 and 3 sit disarmed on the ground.

    Realistic: vehicle 1's BATTERY_STATUS is its open-circuit voltage less
    R (I_base + I_hover) (closed form at hover), the idle ones' less R I_base,
    and the idle ones (their truth level and still) report their own
    estimated attitude, off the truth; ideal: the constant 3.9 V supply and
    the truth, exactly.
    """
    clients = [UdpLink("udpin:127.0.0.1:0", GCS) for _ in STARTS]
    fleet = Fleet(FleetConfig(specs(clients, STARTS), seed=11, realism=realism))
    try:
        v1 = fleet.members[0].vehicle
        v1.set_state((0.0, 0.0, 1.0), motor_thrusts_n=[v1.profile.weight_n / 4] * 4)
        fleet.members[0].server.sm.request_arm(0.0, landed=False, blocked="",
                                               force=True)  # fmt: skip
        got = received(clients, fleet, 3.0)
        assert abs(v1.position_world[2] - 1.0) < 0.01  # it hovers
        for k, m in enumerate(fleet.members):
            v = m.vehicle
            voltage = last(got[k], BatteryStatus).voltages_v[0]
            q_sent = last(got[k], AttitudeQuaternion).q_ned_frd
            if realism == Realism.ideal():
                assert voltage == 3.9
            else:
                bat = v.profile.realism.battery
                load = bat.base_current_a + (bat.hover_current_a if k == 0 else 0.0)
                rest = open_circuit_v(bat, v.battery_remaining)
                expect = rest - bat.internal_resistance_ohm * load
                # sent at most 1 s ago: the cell drains 2.4 mV/s at the top
                assert voltage == pytest.approx(expect, abs=0.005)
            if k == 0:
                continue  # in flight: its truth moved since the last message
            q_truth = q_ned_frd_from_q_world_flu(v.q_world_body)  # the wire's frames
            error = angle_between(q_sent, q_truth)
            if realism == Realism.ideal():
                assert error < 1e-6
            else:
                assert error > 1e-5  # the estimate (IMU noise and bias) is not it
        if realism != Realism.ideal():
            volts = [last(g, BatteryStatus).voltages_v[0] for g in got]
            assert volts[0] < volts[2] - 0.2  # its own cell sags, not the others'
    finally:
        fleet.close()
        for c in clients:
            c.close()


OFFBOARD = (BaseMode.CUSTOM_MODE_ENABLED, Px4MainMode.OFFBOARD)


def _setpoint(target: int, thrust: float) -> SetAttitudeTarget:
    return SetAttitudeTarget(time_boot_ms=0, target_system=target,
                             target_component=MavComponent.AUTOPILOT,
                             type_mask=TYPE_MASK_ATTITUDE,
                             q_ned_frd=(1.0, 0.0, 0.0, 0.0), thrust=thrust)  # fmt: skip


def _command(target: int, command: int, *params: float) -> CommandLong:
    values = dict(zip([f"param{i}" for i in range(1, 8)], params, strict=False))
    return CommandLong(target_system=target, target_component=MavComponent.AUTOPILOT,
                       command=command, **values)  # fmt: skip


def fly_fleet_process(flag: str) -> tuple[list[float], list[float], list[tuple]]:
    """``sitl --vehicles 2 FLAG``: vehicle 1 on the ground at thrust 0.5.

    Returns vehicle 1's and 2's BATTERY_STATUS voltages after the load is
    on, and vehicle 2's last ATTITUDE_QUATERNION of each run.
    """
    gcs = [UdpLink("udpin:127.0.0.1:0", GCS) for _ in range(2)]
    links = [f"udpout:127.0.0.1:{g.local_address[1]}" for g in gcs]
    log = tempfile.TemporaryFile(mode="w+")
    process = start_sitl(links, [(0, 0, 0), (1, 0, 0)], profile="cf21", speed=2.0,
                         seed=3, extra=[flag], stderr=log, stdout=None)  # fmt: skip
    seen: list[list[Received]] = [[], []]

    def pump(seconds: float, stream: bool) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            if stream:
                gcs[0].send(_setpoint(1, 0.5))
            for k in range(2):
                seen[k] += gcs[k].recv(0.005)

    try:
        end = time.monotonic() + 10
        while time.monotonic() < end and not (seen[0] and seen[1]):
            pump(0.05, False)
        pump(0.5, True)  # a setpoint stream before OFFBOARD, as PX4 wants
        gcs[0].send(_command(1, MavCmd.DO_SET_MODE, *OFFBOARD))
        pump(0.3, True)
        gcs[0].send(_command(1, MavCmd.COMPONENT_ARM_DISARM, 1.0))
        pump(0.3, True)
        acks = [r.message.result for r in seen[0] if isinstance(r.message, CommandAck)]
        assert acks == [MavResult.ACCEPTED] * 2, acks
        mark = [len(s) for s in seen]
        pump(1.5, True)  # 3 vehicle s under load
    finally:
        stop_sitl(process)
        for g in gcs:
            g.close()
        log.seek(0)
        stderr = log.read()
        log.close()
    label = "realistic" if flag == "--realistic" else "ideal"
    assert f"2 vehicles at 2x, contact radius 0.15 m, {label}" in stderr
    volts = [
        [r.message.voltages_v[0] for r in s[n:] if isinstance(r.message, BatteryStatus)]
        for s, n in zip(seen, mark, strict=True)
    ]
    quats = [r.message.q_ned_frd for r in seen[1]
             if isinstance(r.message, AttitudeQuaternion)]  # fmt: skip
    return volts[0], volts[1], quats


@pytest.mark.flight
def test_sitl_fleet_process_realistic_and_ideal():
    """``sitl --vehicles 2 --realistic`` over MAVLink: each its own cell and estimate.

    --realistic sags vehicle 1's cell alone and estimates attitude; --ideal
    reports 3.9 V and the true (level) attitude.

    Vehicle 1 is armed in OFFBOARD at thrust 0.5 (below hover: it stays on
    the ground, its motors drawing about 1.5 A); vehicle 2 stays disarmed.
    """
    b = load_profile("cf21").realism.battery
    loaded, idle, quats = fly_fleet_process("--realistic")
    assert loaded and idle and quats
    rest = 4.2 - b.internal_resistance_ohm * b.base_current_a
    assert all(v == pytest.approx(rest, abs=0.003) for v in idle)  # its own cell
    assert max(loaded[len(loaded) // 2 :]) < rest - 0.15  # the motors' current
    ideal_loaded, ideal_idle, ideal_quats = fly_fleet_process("--ideal")
    assert set(ideal_loaded) == set(ideal_idle) == {3.9}
    level = ideal_quats[-1]
    assert all(q == level for q in ideal_quats)  # the truth, on the ground
    assert angle_between(quats[-1], level) > 1e-5  # the estimate drifts off it
