"""An uncompensated cell: the command scaled by (V_ref / V)^2 from its voltage."""

import math

import numpy as np
import pytest

import offboard
from offboard.flight_plan import Reference
from offboard.guidance.battery_sag import ENGAGE_S, FILTER_S, BatterySag
from offboard.guidance.estimation import Estimate
from offboard.guidance.step import Guidance
from offboard.guidance.thrust_map import load_thrust_map
from protocol.frames import q_world_flu_from_q_ned_frd
from protocol.quaternion import q_rotate

REF_V = 3.98
G = np.array([0.0, 0.0, -9.81])


def estimate(t: float, pos: np.ndarray, vel: np.ndarray) -> Estimate:
    z = np.zeros(3)
    return Estimate(t, pos.copy(), vel.copy(), z + 1e-3, z + 1e-2, 0.0, False, True,
                    1, 0)  # fmt: skip


def test_the_factor_is_the_square_of_the_voltage_ratio():
    sag = BatterySag(REF_V)
    assert sag.force_factor() == 1.0  # nothing heard yet
    assert sag.update(0.0, 3.6) is False  # the first voltage believed ...
    assert sag.update(ENGAGE_S - 0.01, 3.6) is False
    assert sag.force_factor() == 1.0
    assert sag.update(ENGAGE_S, 3.6) is True  # ... engages ENGAGE_S later
    assert sag.force_factor() == pytest.approx((REF_V / 3.6) ** 2, rel=1e-12)
    assert sag.update(ENGAGE_S + 0.1, 3.6) is False


def test_one_odd_first_reading_does_not_set_the_factor():
    """A reading at rest (4.17 V) then the hover's at 10 Hz: it engages on those."""
    sag = BatterySag(REF_V)
    sag.update(0.0, 4.17)
    t = 0.0
    while not sag.engaged:
        t += 0.1
        sag.update(t, 3.95)
    assert sag.voltage_v == pytest.approx(3.95, abs=0.02)


def test_the_voltage_is_low_passed_with_its_time_constant():
    """A step from 4.0 to 3.6 V: 63 % of it after FILTER_S, sampled at 10 Hz."""
    sag = BatterySag(REF_V)
    sag.update(0.0, 4.0)
    t = 0.0
    while t < FILTER_S - 1e-9:
        t += 0.1
        sag.update(t, 3.6)
    assert sag.voltage_v == pytest.approx(4.0 - 0.4 * (1 - math.exp(-1)), abs=1e-9)


@pytest.mark.parametrize("bad", [math.nan, math.inf, 0.0, -3.7, 1.0, 10.0, None])
def test_a_voltage_no_cell_gives_is_not_believed(bad):
    """Outside 0.6-1.2 of the reference (a broken sensor): the last good value holds."""
    sag = BatterySag(REF_V)
    sag.update(0.0, 3.8)
    assert sag.update(1.0, bad) is False
    assert sag.voltage_v == 3.8


def test_a_compensating_vehicle_gets_no_factor():
    sag = BatterySag(0.0)
    assert sag.update(0.0, 3.5) is False
    assert sag.force_factor() == 1.0


def _guidance(reference_v: float) -> tuple[Guidance, object]:
    vehicle = offboard.load_mission("table_4_2").vehicle
    tmap = load_thrust_map("cf1-2014")
    return Guidance(vehicle, tmap, battery_reference_v=reference_v), tmap


def _hover(t: float) -> tuple[Reference, Estimate]:
    pos = np.array([0.0, 0.0, 1.0])
    ref = Reference(pos, np.zeros(3), -G, "mission")
    return ref, estimate(t, pos, np.zeros(3))


def test_a_sagging_cell_gets_a_larger_command_for_the_same_force():
    """Same errors, same integral: the force asked for goes up by (V_ref / V)^2."""
    (plain, tmap), (comp, _) = _guidance(0.0), _guidance(REF_V)
    for k in range(int(ENGAGE_S / 0.01) + 1):
        ref, est = _hover(0.01 * k)
        sp_plain = plain.step(0.01 * k, ref, est, 0.0, 3.6)
        sp_comp = comp.step(0.01 * k, ref, est, 0.0, 3.6)
    assert comp.battery.engaged
    f_plain = tmap.force_from_command(sp_plain.thrust * 60000)
    f_comp = tmap.force_from_command(sp_comp.thrust * 60000)
    assert f_comp / f_plain == pytest.approx((REF_V / 3.6) ** 2, rel=1e-6)


def test_the_factor_engaging_after_a_spool_up_keeps_the_force():
    """The integral learned the cell's state on the ground: handed over, no jump."""
    guidance, tmap = _guidance(REF_V)
    for k in range(30):  # 0.3 s on the ground at 2 m/s^2 per s
        guidance.spool_up(0.01 * k, 2.0)
    t = 0.3
    while True:
        ref, est = _hover(t)
        sp = guidance.step(t, ref, est, 0.0, 3.7)
        if guidance.battery.engaged:
            break
        before, t = sp.thrust, t + 0.01
    after = sp.thrust
    assert guidance.battery.force_factor() == pytest.approx((REF_V / 3.7) ** 2)
    assert tmap.force_from_command(after * 60000) == pytest.approx(
        tmap.force_from_command(before * 60000), rel=1e-6
    )


def fly_draining_hover(reference_v: float) -> tuple[float, float]:
    """A point mass under a cell draining 4.10 -> 3.50 V over 60 s, hovering at 50 Hz.

    The vehicle makes the map's force times (V / 3.98)^2 (the 2014 firmware
    sends a duty cycle). Returns (the largest height error after the first
    10 s, m, the start's transient gone: the factor engages after 0.5 s, on
    the ground in a flight; how far the z integral moved over that time,
    m/s^2).
    """
    vehicle = offboard.load_mission("table_4_2").vehicle
    tmap = load_thrust_map("cf1-2014")
    guidance = Guidance(vehicle, tmap, battery_reference_v=reference_v)
    dt = 0.02
    pos, vel = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    errors, integral = [], []
    for k in range(3000):
        t = k * dt
        volts = 4.10 - 0.6 * t / 60.0
        if k % 50 == 0:  # 1 Hz, 10 mV steps; the last one heard, every tick
            reported = round(volts, 2)
        ref, _ = _hover(t)
        sp = guidance.step(t, ref, estimate(t, pos, vel), 0.0, reported)
        force = tmap.force_from_command(sp.thrust * 60000) * (volts / REF_V) ** 2
        up = q_rotate(q_world_flu_from_q_ned_frd(sp.q_ned_frd), [0.0, 0.0, 1.0])
        acc = force / vehicle.mass * up + G
        pos, vel = pos + vel * dt + 0.5 * acc * dt * dt, vel + acc * dt
        if t >= 10.0:
            errors.append(abs(pos[2] - 1.0))
            integral.append(float(guidance.tracker.integral[2]))
    return max(errors), max(integral) - min(integral)


def test_the_drain_is_fed_forward_not_left_to_the_integral():
    """Compensated: the integral stays put and the height within 2 mm (0.4 here).

    Without it the integral trails the drain (a ramp): it moves by about
    the 24 % of g the cell loses, and the height sags behind it (6.9 cm).
    """
    plain_err, plain_moved = fly_draining_hover(0.0)
    comp_err, comp_moved = fly_draining_hover(REF_V)
    assert plain_moved > 1.8  # m/s^2: the drain, learned by the integral
    assert comp_moved < 0.1
    assert comp_err < 2e-3
    assert comp_err < 0.1 * plain_err
