"""Realism at the emulator's faces: flags, MAVLink battery, CRTP pm.vbat, latency.

A real `Sitl` (socket on loopback, nobody listening; what it sends is
captured before the socket, then encoded and decoded by pymavlink), and the
CRTP log variables read off a vehicle with the battery model.
"""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from protocol.codec import Codec
from protocol.messages import BatteryStatus, SysStatus
from sitl.cli import build_parser, config_from_args, main
from sitl.crtp.log_variables import LogInputs, log_variables
from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.thrust_map import hover_command
from sitl.physics.estimate import StateEstimate
from sitl.physics.realism import ENV_VARIABLE, Realism
from sitl.profile import load_profile
from sitl.runner import Sitl
from sitl.vehicle import Vehicle


def sitl_with(*flags: str) -> Sitl:
    args = build_parser().parse_args(
        ["--link", "udpout:127.0.0.1:9", "--seed", "1", *flags]
    )
    return Sitl(config_from_args(args))


def flown(sitl: Sitl, seconds: float) -> list:
    sent: list = []
    sitl._send = lambda out: sent.extend(o.message for o in out)
    try:
        sitl.advance(seconds)
    finally:
        sitl.close()
    return sent


def test_flags_and_environment(monkeypatch):
    monkeypatch.delenv(ENV_VARIABLE, raising=False)  # the default: every effect
    assert config_from_args(build_parser().parse_args([])).realism == (
        Realism.realistic()
    )
    a = build_parser().parse_args(["--realistic"])
    assert config_from_args(a).realism == Realism.realistic()
    a = build_parser().parse_args(["--realism", "battery,drag"])
    assert config_from_args(a).realism == Realism(battery=True, drag=True)
    monkeypatch.setenv(ENV_VARIABLE, "ideal")
    assert config_from_args(build_parser().parse_args([])).realism == Realism()
    monkeypatch.setenv(ENV_VARIABLE, "drag")
    assert config_from_args(build_parser().parse_args([])).realism == Realism(drag=True)
    a = build_parser().parse_args(["--ideal"])
    assert config_from_args(a).realism == Realism()


def test_bad_effect_is_exit_2(capsys):
    assert main(["--realism", "thrust,wings", "--duration", "0"]) == 2
    assert "'wings'" in capsys.readouterr().err


def test_battery_status_and_sys_status_carry_the_model_cell():
    sitl = sitl_with("--realism", "battery")
    sent = flown(sitl, 1.2)
    v = sitl.vehicle
    codec = Codec(1, 1)
    parser = mavlink2.MAVLink(None)
    battery = [m for m in sent if isinstance(m, BatteryStatus)]
    status = [m for m in sent if isinstance(m, SysStatus)]
    assert battery and status
    wire = parser.decode(bytearray(codec.encode(battery[-1])))
    b = load_profile("cf21").realism.battery
    at_rest = 4.2 - b.internal_resistance_ohm * b.base_current_a  # motors off
    assert wire.voltages[0] == round(at_rest * 1000)
    assert wire.current_battery == round(b.base_current_a * 100)
    assert 99 <= wire.battery_remaining <= 100
    assert status[-1].voltage_battery_v == pytest.approx(v.battery_voltage_v, abs=1e-4)
    sent = flown(sitl_with("--ideal"), 1.2)
    ideal = [m for m in sent if isinstance(m, BatteryStatus)]
    assert ideal[-1].voltages_v[0] == 3.9 and math.isnan(ideal[-1].current_battery_a)


def test_crtp_pm_vbat_is_the_sagging_cell():
    p = load_profile("cf21")
    v = Vehicle(p, (0.0, 0.0, 1.0), realism=Realism(battery=True, thrust=True))
    u = round(hover_command(p))
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    for _ in range(100):
        v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        v.step(10)
    inputs = LogInputs(v, StateEstimate())
    by_name = {f"{x.group}.{x.name}": x for x in log_variables()}
    vbat = by_name["pm.vbat"].read(inputs)
    assert vbat == v.battery_voltage_v
    b = p.realism.battery
    assert vbat == pytest.approx(v._battery.open_circuit_v - b.internal_resistance_ohm
                                 * v.battery_current_a)  # fmt: skip
    assert vbat < 4.2 - 0.2  # about 2 A through 0.15 ohm
    assert by_name["pm.vbatMV"].read(inputs) == pytest.approx(vbat * 1000)


def test_lab_latency_where_none_is_asked():
    lab = load_profile("cf21").realism.lab
    c = sitl_with("--realism", "latency")
    try:
        assert c.config.mocap.latency_s == lab.mocap_latency_s
        assert c.config.link_impairment.latency_s == lab.link_latency_s
    finally:
        c.close()
    c = sitl_with("--realism", "latency", "--mocap-latency", "0.02")
    try:
        assert c.config.mocap.latency_s == 0.02
    finally:
        c.close()


def test_battery_soc_flag():
    sitl = sitl_with("--realism", "battery", "--battery-soc", "0.5")
    try:
        assert sitl.vehicle.battery_remaining == 0.5
        b = load_profile("cf21").realism.battery
        assert sitl.vehicle.battery_voltage_v == pytest.approx(
            3.92 - b.internal_resistance_ohm * b.base_current_a
        )
    finally:
        sitl.close()
    flags = ["--realism", "battery", "--battery-soc", "1.5", "--duration", "0"]
    assert main(flags) == 2
