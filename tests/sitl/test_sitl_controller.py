"""SITL firmware: PID law, attitude cascade, setpoint rules, watchdog and tumbles."""

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal
from vehicle_helpers import fly, hovering

from sitl.firmware.attitude_controller import AttitudeController
from sitl.firmware.commander import CommanderState, LegacySetpoint
from sitl.firmware.pid import LowPass2, Pid
from sitl.profile import PidGains, load_profile
from sitl.vehicle import Vehicle

PROFILES = ["cf1-2014", "cf21"]


# -- PID law ------------------------------------------------------------------------


def test_pid_d_on_measurement_has_no_kick_and_d_on_error_does():
    """A setpoint step moves D only when D works on the error (FW-2014)."""
    gains = PidGains(kp=0.0, ki=0.0, kd=1.0)
    current = Pid(gains, 0.01, d_on_measurement=True)
    old = Pid(gains, 0.01, d_on_measurement=False)
    assert current.update(10.0, 0.0) == 0.0
    assert old.update(10.0, 0.0) == pytest.approx(1000.0)
    assert current.update(10.0, 1.0) == pytest.approx(-100.0)


def test_pid_integral_and_output_limits():
    """The error integral stops at ±integral_limit; the output at output_limit."""
    pid = Pid(PidGains(kp=0.0, ki=500.0, kd=0.0, integral_limit=33.3), 0.002, True)
    for _ in range(1000):
        out = pid.update(100.0, 0.0)
    assert pid.integral == 33.3 and out == pytest.approx(16650.0)
    for _ in range(2000):
        out = pid.update(-100.0, 0.0)
    assert pid.integral == -33.3
    limited = Pid(PidGains(kp=10.0, ki=0.0, kd=0.0, output_limit=5.0), 0.002, True)
    assert limited.update(100.0, 0.0) == 5.0 and limited.update(-100.0, 0.0) == -5.0


def test_yaw_pid_wraps_error_and_delta():
    """179° wanted, -179° measured is a -2° error; a wrap in the D delta is no kick."""
    pid = Pid(PidGains(kp=1.0, ki=0.0, kd=1.0), 0.01, True, wrap=True)
    assert pid.update(179.0, -179.0) == pytest.approx(-2.0 - (-179.0) / 0.01)
    pid.reset(179.5)
    assert pid.update(179.0, -179.5) == pytest.approx(-1.5 - 1.0 / 0.01)


def test_gyro_lowpass_is_the_butterworth_design():
    """80 Hz at 1 kHz matches scipy's 2nd-order Butterworth and has unit DC gain."""
    lpf = LowPass2(1000.0, 80.0)
    b, a = signal.butter(2, 80.0, fs=1000.0)
    assert (lpf.b0, lpf.b1, lpf.b2) == pytest.approx(tuple(b), rel=1e-12)
    assert (1.0, lpf.a1, lpf.a2) == pytest.approx(tuple(a), rel=1e-12)
    x = np.random.default_rng(0).normal(size=200)
    assert [lpf.update(v) for v in x] == pytest.approx(signal.lfilter(b, a, x))


def test_rate_outputs_saturate_to_int16():
    """A huge rate error gives exactly ±32767 counts, not more."""
    profile = load_profile("cf21")
    ctrl = AttitudeController(profile.controller, profile.rates)
    ctrl.update(2, 30000.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (-2000.0, 2000.0, 0.0))
    assert ctrl.roll_out == 32767 and ctrl.pitch_out == 32767
    assert isinstance(ctrl.roll_out, int)


def test_zero_thrust_resets_the_pids_and_yaw_setpoint():
    """Zero thrust: outputs 0, integrals 0, yaw setpoint = current yaw."""
    profile = load_profile("cf21")
    ctrl = AttitudeController(profile.controller, profile.rates)
    for step in range(2, 200, 2):
        ctrl.update(step, 30000.0, (5.0, 5.0, 30.0), (0.0, 0.0, 0.0), (0, 0, 0))
    assert ctrl.roll.integral != 0 and ctrl.roll_rate.integral != 0
    assert ctrl.yaw_des != 0 and ctrl.roll_out != 0
    ctrl.update(201, 0.0, (5.0, 5.0, 30.0), (1.0, 2.0, 42.0), (0, 0, 0))
    assert (ctrl.roll_out, ctrl.pitch_out, ctrl.yaw_out) == (0, 0, 0)
    assert ctrl.roll.integral == ctrl.roll_rate.integral == ctrl.yaw.integral == 0
    assert ctrl.yaw_des == 42.0


# -- step responses ------------------------------------------------------------------


def step_response(profile, axis: str, seconds: float = 3.5) -> dict:
    """A 10° roll or (legacy) pitch step at hover thrust, with its figures."""
    vehicle, u = hovering(profile)
    sp = (
        LegacySetpoint(10.0, 0.0, 0.0, u)
        if axis == "roll"
        else LegacySetpoint(0.0, 10.0, 0.0, u)
    )
    angle, out, cross = [], [], []
    ctrl = vehicle.controller
    for k in range(round(seconds * 1000)):
        if k % 10 == 0:
            vehicle.set_setpoint(sp)
        vehicle.step()
        roll, pitch, _ = (math.degrees(a) for a in vehicle.euler_world())
        angle.append(roll if axis == "roll" else -pitch)  # legacy pitch: nose up
        cross.append(abs(pitch) if axis == "roll" else abs(roll))
        out.append(ctrl.roll_out if axis == "roll" else ctrl.pitch_out)
    y = np.array(angle)
    out = np.abs(np.array(out))
    t10 = np.argmax(y >= 1.0) / 1000
    t90 = np.argmax(y >= 9.0) / 1000
    return {
        "rise_s": t90 - t10,
        "overshoot": (y.max() - 10.0) / 10.0,
        "saturated": float(np.mean(out >= 32767)),
        "out_early": out[:500].max(),
        "out_late": out[-1000:].max(),
        "cross_deg": max(cross),
        "final": y[-1],
    }


# Bounds. With an ideal (infinitely fast) rate loop the angle axis is
# (kp s + ki)/(s^2 + kp s + ki): cf21 (6, 3): rise 303 ms, 6.0 % overshoot;
# cf1-2014 (3.5, 2): rise 460 ms, 10.1 % overshoot (see test below). The
# real inner loop, the sampling and the motor lag shorten the rise by a few
# tens of ms (notes §12: 263 ... 272 ms and 5.8 % for the cf21 gains), so
# the bounds are about ±15-25 % around those values.
STEP_BOUNDS = {
    "cf21": {"rise_s": (0.22, 0.32), "overshoot": (0.03, 0.09)},
    "cf1-2014": {"rise_s": (0.37, 0.53), "overshoot": (0.06, 0.15)},
}


def test_ideal_inner_loop_reference_figures():
    """The reference figures quoted for STEP_BOUNDS come from the angle loop alone."""
    t = np.linspace(0.0, 6.0, 60001)
    for (kp, ki), rise, over in [((6, 3), 0.303, 0.060), ((3.5, 2), 0.460, 0.101)]:
        _, y = signal.step(signal.lti([kp, ki], [1, kp, ki]), T=t)
        assert t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)] == pytest.approx(
            rise, abs=0.002
        )
        assert y.max() - 1 == pytest.approx(over, abs=0.002)


@pytest.mark.parametrize("axis", ["roll", "pitch"])
@pytest.mark.parametrize("name", PROFILES)
def test_attitude_step_response(name, axis):
    """10° step at hover: rise and overshoot in bounds, no limit cycle, no coupling."""
    fig = step_response(load_profile(name), axis)
    low, high = STEP_BOUNDS[name]["rise_s"]
    assert low <= fig["rise_s"] <= high
    low, high = STEP_BOUNDS[name]["overshoot"]
    assert low <= fig["overshoot"] <= high
    assert fig["saturated"] < 0.01  # the rate command is (almost) never at int16
    assert fig["out_late"] < 0.1 * fig["out_early"]  # the transient decays
    assert fig["cross_deg"] < 0.05
    assert fig["final"] == pytest.approx(10.0, abs=0.5)


def test_limit_cycle_check_bites_without_gyro_filter_and_motor_lag():
    """Notes §12: cf21 gains, no gyro low-pass, instant motors -> rate saturates."""
    profile = load_profile("cf21")
    bare = dataclasses.replace(
        profile,
        motor_time_constant_s=0.0,
        controller=dataclasses.replace(profile.controller, gyro_lowpass_hz=0.0),
    )
    fig = step_response(bare, "roll", seconds=1.5)
    assert fig["saturated"] > 0.5


@pytest.mark.parametrize("name", PROFILES)
def test_yaw_rate_step(name):
    """Yaw field +30 deg/s (clockwise) gives a -30 deg/s body z rate."""
    vehicle, u = hovering(name)
    rates = []
    for _ in range(300):
        vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 30.0, u))
        vehicle.step(10)
        rates.append(math.degrees(vehicle.omega_body[2]))
    rates = np.array(rates)
    t90 = np.argmax(rates <= -27.0) / 100
    assert 0.1 < t90 < 0.6
    assert rates[-20:].mean() == pytest.approx(-30.0, rel=0.05)  # PI: slow tail
    assert rates.min() > -30.0 * 1.15


@pytest.mark.parametrize("name", PROFILES)
def test_integral_limits_hold_on_the_ground(name):
    """Held level on the ground, a 20° roll wish winds the integrals to their limits."""
    profile = load_profile(name)
    vehicle = Vehicle(profile)
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    fly(vehicle, LegacySetpoint(20.0, 0.0, 0.0, 20000), 4.0)
    assert vehicle.landed
    ctrl = vehicle.controller
    gains = profile.controller
    assert ctrl.roll.integral == gains.roll_angle.integral_limit
    assert ctrl.roll_rate.integral == gains.roll_rate.integral_limit


# -- setpoint rules -------------------------------------------------------------------


def test_thrust_lock_cf21():
    """cf21 ignores thrust until a thrust == 0 packet arrives."""
    vehicle = Vehicle(load_profile("cf21"))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, 30000), 0.2)
    assert vehicle.thrust_locked and vehicle.motor_commands == (0, 0, 0, 0)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, 0), 0.02)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, 30000), 0.02)
    assert not vehicle.thrust_locked and vehicle.motor_commands == (30000,) * 4


def test_no_thrust_lock_cf1():
    """cf1-2014 runs the motors from the first packet."""
    vehicle = Vehicle(load_profile("cf1-2014"))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, 30000), 0.02)
    assert vehicle.motor_commands == (30000,) * 4


@pytest.mark.parametrize(
    ("name", "off", "on"), [("cf21", 999, 1000), ("cf1-2014", 10000, 10001)]
)
def test_motors_off_below_the_threshold(name, off, on):
    """Raw thrust below the profile's threshold stops the motors."""
    vehicle = Vehicle(load_profile(name))
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, off), 0.02)
    assert vehicle.motor_commands == (0, 0, 0, 0)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, on), 0.02)
    assert vehicle.motor_commands == (on,) * 4


@pytest.mark.parametrize("name", PROFILES)
def test_thrust_cap(name):
    """Raw thrust above 60000 is capped at 60000."""
    vehicle = Vehicle(load_profile(name))
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, 65535), 0.02)
    assert vehicle.motor_commands == (60000,) * 4


def test_motors_disabled_means_zero():
    """set_motors_enabled(False) forces the motors to 0 whatever the setpoint."""
    vehicle, u = hovering("cf21")
    vehicle.set_motors_enabled(False)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.05)
    assert vehicle.motor_commands == (0, 0, 0, 0)
    vehicle.set_motors_enabled(True)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.01)
    assert min(vehicle.motor_commands) > 0


def test_setpoint_fields_are_validated():
    """The packet holds a uint16 thrust and finite angles."""
    with pytest.raises(ValueError, match="thrust = 70000"):
        LegacySetpoint(0.0, 0.0, 0.0, 70000)
    with pytest.raises(ValueError, match="thrust = 1.5"):
        LegacySetpoint(0.0, 0.0, 0.0, 1.5)
    with pytest.raises(ValueError, match="roll_deg = nan"):
        LegacySetpoint(float("nan"), 0.0, 0.0, 0)


# -- watchdog ------------------------------------------------------------------------


def first_time_in(vehicle: Vehicle, state: CommanderState, seconds: float) -> float:
    """Step 1 ms at a time; vehicle time when ``state`` is first reported."""
    for _ in range(round(seconds * 1000)):
        vehicle.step()
        if vehicle.commander_state is state:
            return vehicle.t - Vehicle.DT  # the tick that ran the firmware
    raise AssertionError(f"never reached {state}")


@pytest.mark.parametrize("name", PROFILES)
def test_watchdog_timing(name):
    """Level-out after 0.5 s (thrust kept), motors off after 2 s, to one tick.

    One tick is the loop that runs the check: the stabilizer tick for
    cf1-2014 (2 ms), the supervisor tick for cf21 (25 Hz: 40 ms).
    """
    profile = load_profile(name)
    tick_ms = 1000 // (
        profile.rates.supervisor_hz if name == "cf21" else profile.rates.main_hz
    )
    vehicle, u = hovering(name)
    fly(vehicle, LegacySetpoint(5.0, 0.0, 0.0, u), 1.0)
    assert vehicle.commander_state is CommanderState.FLYING
    last = vehicle.t - 0.010  # fly() sent its last packet 10 ms ago
    t_level = first_time_in(vehicle, CommanderState.LEVEL_OUT, 1.0)
    assert 500 < round((t_level - last) * 1000) <= 500 + tick_ms
    assert min(vehicle.motor_commands) > 0.8 * u  # thrust kept
    vehicle.step(800)
    assert abs(math.degrees(vehicle.euler_world()[0])) < 1.0  # levelled out
    cut = CommanderState.LOCKED if name == "cf21" else CommanderState.CUT
    t_cut = first_time_in(vehicle, cut, 2.0)
    assert 2000 < round((t_cut - last) * 1000) <= 2000 + tick_ms
    assert vehicle.motor_commands == (0, 0, 0, 0)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.1)
    if name == "cf21":  # locked: a reboot is needed
        assert vehicle.commander_state is CommanderState.LOCKED
        assert vehicle.motor_commands == (0, 0, 0, 0)
    else:  # 2014: nothing latched
        assert vehicle.commander_state is CommanderState.FLYING
        assert min(vehicle.motor_commands) > 0


def test_fresh_setpoint_ends_level_out_cf21():
    """A packet during level-out returns cf21 to FLYING at the next supervisor tick."""
    vehicle, u = hovering("cf21")
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.2)
    vehicle.step(600)
    assert vehicle.commander_state is CommanderState.LEVEL_OUT
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.05)
    assert vehicle.commander_state is CommanderState.FLYING


def test_idle_cf21_has_no_watchdog():
    """On the ground with motors never run, silence is not a failsafe (cf21)."""
    vehicle = Vehicle(load_profile("cf21"))
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    vehicle.step(3000)
    assert vehicle.commander_state is CommanderState.IDLE


# -- tumble ------------------------------------------------------------------------


def test_tumble_cut_off_cf21():
    """On its back with motors running, cf21 stops them after 0.1 s (+ 2 ticks)."""
    vehicle, u = hovering("cf21", z=0.0)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.2)
    assert vehicle.commander_state is CommanderState.FLYING
    vehicle.set_state((0.0, 0.0, 0.0), q_world_body=(0.0, 1.0, 0.0, 0.0))
    flipped = vehicle.t
    assert vehicle.specific_force_body_g[2] == pytest.approx(-1.0)
    while not vehicle.tumbled:
        vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        vehicle.step()
        assert vehicle.t - flipped < 1.0
    stopped = vehicle.t - Vehicle.DT - flipped
    assert 0.1 < stopped <= 0.1 + 2 / 25
    vehicle.step()
    assert vehicle.motor_commands == (0, 0, 0, 0)
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 0.5)
    assert vehicle.tumbled and vehicle.motor_commands == (0, 0, 0, 0)


def test_upright_on_the_ground_and_cf1_never_tumble():
    """Sitting on its feet never trips the check; cf1-2014 has no check at all."""
    vehicle = Vehicle(load_profile("cf21"))
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, 20000), 2.0)
    assert not vehicle.tumbled and vehicle.landed
    vehicle, u = hovering("cf1-2014", z=0.0)
    vehicle.set_state((0.0, 0.0, 0.0), q_world_body=(0.0, 1.0, 0.0, 0.0))
    fly(vehicle, LegacySetpoint(0.0, 0.0, 0.0, u), 1.5)
    assert not vehicle.tumbled and min(vehicle.motor_commands) > 0
