"""The tracking controller: signs, feedforward, envelope, anti-windup, closed loop."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from offboard.guidance.tracking import Envelope, TrackingController, TrackingGains
from offboard.mission.model import GRAVITY_WORLD, VehicleLimits

LIMITS = VehicleLimits(
    mass=0.019, thrust_min=0.028, thrust_max=0.279, tilt_max=math.radians(45)
)
ENV = Envelope.from_limits(LIMITS)
HOVER = -GRAVITY_WORLD
ZERO = np.zeros(3)


def controller(**changes) -> TrackingController:
    """A controller with the default gains, some of them changed."""
    return TrackingController(dataclasses.replace(TrackingGains(), **changes), ENV)


def command(ctrl, t=0.0, e_pos=ZERO, e_vel=ZERO, ref_u=HOVER):
    """One update with the vehicle at the origin, at rest, and the given errors."""
    return ctrl.update(t, e_pos, e_vel, ref_u, ZERO, ZERO)


def azimuth(v) -> float:
    """Direction of the horizontal part of ``v``, rad."""
    return math.atan2(v[1], v[0])


def test_envelope_from_limits():
    """The envelope is the vehicle's thrust per mass and tilt limit."""
    assert ENV.rho1 == pytest.approx(0.028 / 0.019)
    assert ENV.rho2 == pytest.approx(0.279 / 0.019)
    assert ENV.tilt_max == pytest.approx(math.pi / 4)
    with pytest.raises(ValueError, match="rho2"):
        Envelope(rho1=2.0, rho2=1.0, tilt_max=0.5)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_position_and_velocity_errors_push_towards_the_reference(axis):
    """A reference ahead on an axis, in position or velocity, raises U on it."""
    gains = TrackingGains()
    step = np.eye(3)[axis] * 0.1
    by_pos = command(controller(), e_pos=step)
    by_vel = command(controller(), e_vel=step)
    assert by_pos.u_world[axis] - HOVER[axis] == pytest.approx(gains.kp[axis] * 0.1)
    assert by_vel.u_world[axis] - HOVER[axis] == pytest.approx(gains.kd[axis] * 0.1)
    np.testing.assert_allclose(by_pos.e_pos, step)
    np.testing.assert_allclose(by_vel.e_vel, step)
    assert not by_pos.saturated and not by_vel.saturated


def test_error_is_reference_minus_estimate():
    """The vehicle past the reference gets a command back towards it."""
    ctrl = controller()
    cmd = ctrl.update(0.0, [1.0, 0, 1], ZERO, HOVER, [1.2, 0, 1], [0.0, 0.3, 0])
    np.testing.assert_allclose(cmd.e_pos, [-0.2, 0, 0], atol=1e-15)
    np.testing.assert_allclose(cmd.e_vel, [0, -0.3, 0])
    assert cmd.u_world[0] < 0 and cmd.u_world[1] < 0


def test_feedforward_passes_through_with_zero_error():
    """With the vehicle on the reference, U is the plan's u exactly."""
    ref_u = np.array([1.5, -2.0, 10.5])
    ctrl = controller()
    for t in (0.0, 0.02, 0.04):
        state = ([1, 2, 3], [0.5, 0, -0.1])
        cmd = ctrl.update(t, *state, ref_u, *state)
        np.testing.assert_array_equal(cmd.u_world, ref_u)
        assert not cmd.saturated
        np.testing.assert_array_equal(cmd.integral, ZERO)


def test_integral_acts_on_z_only_by_default():
    """The thesis' integral: z only; the first update does not integrate."""
    ki = TrackingGains().ki
    e = np.array([0.1, -0.1, 0.1])
    ctrl = controller()
    np.testing.assert_array_equal(command(ctrl, 0.0, e).integral, ZERO)
    cmd = command(ctrl, 0.5, e)
    np.testing.assert_allclose(cmd.integral, [0, 0, ki[2] * 0.1 * 0.5])
    assert cmd.u_world[0] - HOVER[0] == pytest.approx(TrackingGains().kp[0] * 0.1)


def test_integral_acts_on_all_axes_with_all():
    """With integral_axes = "all" every axis integrates, with variable dt."""
    ki = TrackingGains().ki
    e = np.array([0.1, -0.1, 0.1])
    ctrl = controller(integral_axes="all")
    for t in (1.0, 1.2, 1.5):
        cmd = command(ctrl, t, e)
    np.testing.assert_allclose(cmd.integral, ki * e * 0.5)
    ctrl.reset()
    np.testing.assert_array_equal(command(ctrl, 7.0, e).integral, ZERO)


def test_integral_is_clamped():
    """Each axis of the integral contribution stays within integral_limit."""
    ctrl = controller(integral_axes="all", integral_limit=0.3)
    e = np.array([0.05, -0.05, 0.05])
    for k in range(1000):
        cmd = command(ctrl, 0.01 * k, e)
    np.testing.assert_allclose(cmd.integral, [0.3, -0.3, 0.3])
    assert ENV.contains(cmd.u_world)


def test_time_must_not_go_backwards():
    """An update before the previous one is refused."""
    ctrl = controller()
    command(ctrl, 1.0)
    with pytest.raises(ValueError, match="before the previous"):
        command(ctrl, 0.5)


def test_bad_gains_are_refused():
    """Negative gains and unknown axes name the field."""
    with pytest.raises(ValueError, match="kp"):
        TrackingGains(kp=np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="integral_axes"):
        TrackingGains(integral_axes="xy")


def test_huge_climb_demand_gives_full_thrust_straight_up():
    """Vertical first: a huge error up and sideways is all thrust to altitude."""
    cmd = command(controller(), e_pos=[1e3, -5e2, 1e3])
    assert cmd.saturated
    np.testing.assert_allclose(cmd.u_world, [0, 0, ENV.rho2])


def test_huge_horizontal_error_keeps_altitude_and_direction():
    """Hovering, a huge sideways error tilts to the cone edge towards it."""
    e = np.array([300.0, -400.0, 0.0])
    cmd = command(controller(), e_pos=e)
    u = cmd.u_world
    assert cmd.saturated
    assert u[2] == pytest.approx(HOVER[2])
    assert math.atan2(math.hypot(u[0], u[1]), u[2]) == pytest.approx(ENV.tilt_max)
    assert azimuth(u) == pytest.approx(azimuth(e))
    assert ENV.contains(u)


def test_huge_error_with_climb_saturates_the_norm_inside_the_cone():
    """With U_z within range, a huge error gives |U| = rho2, direction kept."""
    e = np.array([300.0, 400.0, 0.0])
    ref_u = np.array([0.0, 0.0, 12.0])
    u = command(controller(), e_pos=e, ref_u=ref_u).u_world
    assert np.linalg.norm(u) == pytest.approx(ENV.rho2)
    assert u[2] == pytest.approx(12.0)
    assert azimuth(u) == pytest.approx(azimuth(e))
    assert u[2] >= np.linalg.norm(u) * math.cos(ENV.tilt_max)


@pytest.mark.parametrize("sideways", [0.0, 0.5])
def test_large_downward_demand_gives_least_thrust_not_zero(sideways):
    """Diving harder than free fall is |U| = rho1 (motors' minimum)."""
    cmd = command(controller(), e_pos=[sideways, 0, -1e3])
    assert cmd.saturated
    assert np.linalg.norm(cmd.u_world) == pytest.approx(ENV.rho1)
    assert ENV.contains(cmd.u_world)
    if sideways == 0.0:
        np.testing.assert_allclose(cmd.u_world, [0, 0, ENV.rho1])


finite_u = arrays(np.float64, 3, elements=st.floats(-100, 100, allow_nan=False))


@given(finite_u)
def test_limit_lands_in_the_envelope_and_is_idempotent(u):
    """Any U is brought inside; inside U are left alone (to rounding)."""
    out = ENV.limit(u)
    assert ENV.contains(out)
    np.testing.assert_allclose(ENV.limit(out), out, atol=1e-12)
    if ENV.contains(u, tol=0.0):
        np.testing.assert_allclose(out, u, rtol=1e-15, atol=1e-15)


horizontal = st.floats(-100, 100, allow_nan=False)
below_full_thrust = st.tuples(
    horizontal, horizontal, st.floats(-100, ENV.rho2, exclude_max=True)
).map(np.array)
feasible_altitude = st.tuples(
    horizontal, horizontal, st.floats(ENV.rho1, ENV.rho2)
).map(np.array)


@given(below_full_thrust, feasible_altitude)
def test_limit_keeps_azimuth_and_feasible_altitude(u, v):
    """Below full thrust, the horizontal direction is kept; U_z too if feasible."""
    out = ENV.limit(u)
    h_in, h_out = math.hypot(u[0], u[1]), math.hypot(out[0], out[1])
    assume(h_in > 1e-6 and h_out > 1e-9)  # an azimuth to keep, on both sides
    assert math.cos(azimuth(out) - azimuth(u)) == pytest.approx(1.0)
    assert ENV.limit(v)[2] == pytest.approx(v[2])


def naive_output(u_raw, integral, e_pos, dt, ki, limit):
    """A PID without anti-windup: always integrates, then clamps and limits."""
    integral = float(np.clip(integral + ki * e_pos * dt, -limit, limit))
    return ENV.limit(u_raw + np.array([0, 0, integral])), integral


def fly_held_then_released(hold, naive=False, dt=0.01, t_end=20.0):
    """1-D vertical point mass held on the ground for ``hold`` s, reference 2 m up.

    Returns the heights after release (m) and the largest |integral| (m/s^2).
    The integral is slow (``ki = 1.5``) so that a fresh flight stays inside
    its limit and a wound-up one shows as extra overshoot.
    """
    gains = TrackingGains(ki=np.array([1.0, 1.0, 1.5]))
    ctrl = TrackingController(gains, ENV)
    z, vz, integral = 0.0, 0.0, 0.0
    heights, worst = [], 0.0
    for k in range(int(t_end / dt)):
        t = k * dt
        e, ev = 2.0 - z, -vz
        if naive:
            pd = gains.kp * np.array([0, 0, e]) + gains.kd * np.array([0, 0, ev])
            u, integral = naive_output(
                pd + HOVER, integral, e, dt if k else 0.0, gains.ki[2], 2.0
            )
        else:
            cmd = ctrl.update(t, [0, 0, 2.0], ZERO, HOVER, [0, 0, z], [0, 0, vz])
            u, integral = cmd.u_world, float(cmd.integral[2])
        worst = max(worst, abs(integral))
        if t >= hold:
            az = u[2] + GRAVITY_WORLD[2]
            z, vz = z + vz * dt + 0.5 * az * dt * dt, vz + az * dt
            heights.append(z)
    return np.array(heights), worst


def test_anti_windup_after_long_saturation():
    """Held down 10 s, saturated: no windup, recovery as if never held."""
    held, worst = fly_held_then_released(hold=10.0)
    fresh, fresh_worst = fly_held_then_released(hold=0.0)
    assert worst <= TrackingGains().integral_limit
    assert fresh_worst < TrackingGains().integral_limit
    overshoot = held.max() - 2.0
    assert overshoot < 0.25
    assert overshoot == pytest.approx(fresh.max() - 2.0, abs=1e-3)
    assert held[-1] == pytest.approx(2.0, abs=0.05)
    naive, naive_worst = fly_held_then_released(hold=10.0, naive=True)
    assert naive_worst == pytest.approx(2.0)
    assert naive.max() - 2.0 > overshoot + 0.05  # the test can tell windup apart


def test_integral_frozen_while_saturated():
    """During the hold the integral does not move (every step saturated)."""
    ctrl = controller(integral_limit=100.0)
    for k in range(1000):
        cmd = ctrl.update(0.01 * k, [0, 0, 2.0], ZERO, HOVER, ZERO, ZERO)
        assert cmd.saturated
    np.testing.assert_array_equal(cmd.integral, ZERO)


def circle_reference(t: float):
    """Circle of radius 1 m at 1 rad/s, bobbing in z: position, velocity, u."""
    c, s = math.cos(t), math.sin(t)
    pos = np.array([c, s, 1.0 + 0.3 * math.sin(0.5 * t)])
    vel = np.array([-s, c, 0.15 * math.cos(0.5 * t)])
    acc = np.array([-c, -s, -0.075 * math.sin(0.5 * t)])
    return pos, vel, acc - GRAVITY_WORLD


def fly_circle(lag, efficiency, start_offset, t_end=20.0, dt=0.005):
    """Point mass with a first-order lag on U and a thrust efficiency.

    Returns the times (s), the position errors (m, (N, 3)) and whether every
    command was inside the envelope.
    """
    ctrl = TrackingController(TrackingGains(), ENV)
    pos, vel, u_actual = circle_reference(0.0)
    pos = pos + np.asarray(start_offset)
    times, errors, inside = [], [], True
    blend = 1.0 if lag == 0 else dt / lag
    for k in range(int(t_end / dt)):
        t = k * dt
        cmd = ctrl.update(t, *circle_reference(t), pos, vel)
        inside &= ENV.contains(cmd.u_world)
        times.append(t)
        errors.append(cmd.e_pos)
        u_actual = u_actual + (cmd.u_world - u_actual) * blend
        acc = efficiency * u_actual + GRAVITY_WORLD
        pos, vel = pos + vel * dt + 0.5 * acc * dt * dt, vel + acc * dt
    return np.array(times), np.array(errors), inside


def test_closed_loop_tracks_a_moving_reference():
    """An ideal point mass 0.41 m off converges onto a moving reference."""
    times, errors, inside = fly_circle(0.0, 1.0, [0.3, -0.2, -0.2])
    norms = np.linalg.norm(errors, axis=1)
    assert inside
    assert norms[0] == pytest.approx(math.sqrt(0.17))
    assert norms[times > 15.0].max() < 0.005


def test_closed_loop_with_attitude_lag_and_weak_thrust():
    """With the attitude loop's lag (0.15 s) and 10 % less thrust, still close."""
    times, errors, inside = fly_circle(0.15, 0.9, [0.0, 0.0, 0.0])
    late = times > 15.0
    assert inside
    # The sag before the integral acts is about the thrust deficit / kp_z.
    assert np.abs(errors[:, 2]).max() < (1 - 0.9) * 9.81 / 6.25 + 0.02
    assert np.abs(errors[late, 2]).max() < 0.01  # the z integral removes the bias
    # Horizontally: 10 % of the 1 m/s^2 centripetal demand over kp_xy = 2 is
    # 5 cm of steady lag (no horizontal integral by default), plus the lag's.
    assert np.linalg.norm(errors[late], axis=1).max() < 0.08
