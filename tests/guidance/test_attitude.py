"""Thrust vector to attitude: closed forms, frames, yaw modes, masks."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink

from offboard.guidance.attitude import (
    MIN_TRAVEL_SPEED,
    TYPE_MASK_ATTITUDE,
    TYPE_MASK_YAW_RATE,
    AttitudeCommander,
    YawMode,
    attitude_command,
    attitude_from_thrust,
    travel_yaw,
)
from protocol.frames import ned_from_world, q_world_flu_from_q_ned_frd
from protocol.quaternion import (
    euler_zyx_from_q,
    q_angle_between,
    q_from_euler_zyx,
    q_rotate,
)

MASS = 0.019
TILT_MAX = math.radians(45)
S = math.sqrt(0.5)
ZERO = np.zeros(3)


def hold(u, yaw, mass=MASS):
    """The HOLD command for ``u`` at world yaw ``yaw``."""
    return attitude_command(u, YawMode.HOLD, yaw, 0.0, ZERO, mass)


def tilted(theta, azimuth, norm=10.0):
    """``U`` of length ``norm`` tilted ``theta`` from +z towards ``azimuth``."""
    return norm * np.array(
        [
            math.sin(theta) * math.cos(azimuth),
            math.sin(theta) * math.sin(azimuth),
            math.cos(theta),
        ]
    )


def body_z(cmd):
    """World direction of the body z (up) axis of a command's attitude."""
    return q_rotate(q_from_euler_zyx(cmd.roll, cmd.pitch, cmd.yaw), [0, 0, 1])


def test_masks_match_mavlink():
    """7 ignores the three body rates; 3 keeps the yaw rate."""
    roll = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    pitch = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    yaw = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
    assert TYPE_MASK_ATTITUDE == roll | pitch | yaw
    assert TYPE_MASK_YAW_RATE == roll | pitch


@pytest.mark.parametrize("yaw", [0.0, 0.5, math.pi / 2, 2.0, -2.5, math.pi])
def test_straight_up_is_level_at_the_yaw(yaw):
    """U along +z: level, and q_ned_frd is the NED yaw quaternion pi/2 - yaw."""
    cmd = hold([0, 0, 9.81], yaw)
    assert (cmd.roll, cmd.pitch) == (0.0, 0.0)
    yaw_ned = math.pi / 2 - yaw
    expected = np.array([math.cos(yaw_ned / 2), 0, 0, math.sin(yaw_ned / 2)])
    expected = -expected if expected[0] < 0 else expected
    np.testing.assert_allclose(cmd.q_ned_frd, expected, atol=1e-15)
    assert math.cos(cmd.yaw_ned - yaw_ned) == pytest.approx(1.0)
    assert -math.pi < cmd.yaw_ned <= math.pi


def test_east_facing_level_is_the_mavlink_east_quaternion():
    """Yaw 0 (facing East, world +x) is NED yaw +90 deg: [sqrt 1/2, 0, 0, sqrt 1/2]."""
    cmd = hold([0, 0, 5.0], 0.0)
    np.testing.assert_allclose(cmd.q_ned_frd, [S, 0, 0, S], atol=1e-15)
    assert cmd.yaw_ned == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("theta", [0.1, 0.3, TILT_MAX])
def test_tilt_towards_east_at_yaw_0_is_nose_down(theta):
    """Towards world +x at yaw 0: thesis pitch +theta, NED pitch -theta (nose down).

    Facing East, thrust tilted East means the nose dips. In NED/FRD that is
    ``Rz(pi/2) Ry(-theta)``:
    ``q = [S cos(theta/2), S sin(theta/2), -S sin(theta/2), S cos(theta/2)]``.
    """
    cmd = hold(tilted(theta, 0.0), 0.0)
    assert cmd.roll == pytest.approx(0.0, abs=1e-15)
    assert cmd.pitch == pytest.approx(theta)
    c, s = math.cos(theta / 2), math.sin(theta / 2)
    np.testing.assert_allclose(cmd.q_ned_frd, [S * c, S * s, -S * s, S * c], atol=1e-15)
    roll_ned, pitch_ned, yaw_ned = euler_zyx_from_q(cmd.q_ned_frd)
    assert roll_ned == pytest.approx(0.0, abs=1e-15)
    assert pitch_ned == pytest.approx(-theta)
    assert yaw_ned == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("theta", [0.2, 0.6])
def test_at_yaw_90_north_is_pitch_and_east_is_roll(theta):
    """Facing North (yaw 90 deg): North is forward (pitch), East is right (roll).

    NED yaw is 0, so the NED quaternions are plain: forward tilt (nose down)
    ``[cos, 0, -sin, 0]``; tilt to the right (right side down, positive roll
    in both conventions) ``[cos, sin, 0, 0]``, half angles.
    """
    c, s = math.cos(theta / 2), math.sin(theta / 2)
    north = hold(tilted(theta, math.pi / 2), math.pi / 2)
    assert (north.roll, north.pitch) == pytest.approx((0.0, theta), abs=1e-15)
    np.testing.assert_allclose(north.q_ned_frd, [c, 0, -s, 0], atol=1e-15)
    east = hold(tilted(theta, 0.0), math.pi / 2)
    assert (east.roll, east.pitch) == pytest.approx((theta, 0.0), abs=1e-15)
    np.testing.assert_allclose(east.q_ned_frd, [c, s, 0, 0], atol=1e-15)
    assert euler_zyx_from_q(east.q_ned_frd) == pytest.approx((theta, 0, 0), abs=1e-15)


def test_at_yaw_30_tilt_along_the_heading_is_pure_pitch():
    """Tilting towards the nose at yaw 30 deg: pitch only; NED yaw 60 deg."""
    yaw, theta = math.radians(30), 0.4
    cmd = hold(tilted(theta, yaw), yaw)
    assert (cmd.roll, cmd.pitch) == pytest.approx((0.0, theta), abs=1e-15)
    expected = q_from_euler_zyx(0.0, -theta, math.radians(60))
    assert q_angle_between(cmd.q_ned_frd, expected) == pytest.approx(0, abs=1e-12)
    left = hold(tilted(theta, yaw + math.pi / 2), yaw)
    assert (left.roll, left.pitch) == pytest.approx((-theta, 0.0), abs=1e-15)


@given(
    theta=st.floats(0.0, TILT_MAX),
    azimuth=st.floats(-math.pi, math.pi),
    norm=st.floats(1.0, 20.0),
    yaw=st.floats(-10.0, 10.0),
)
def test_body_z_reproduces_thrust_direction_in_the_cone(theta, azimuth, norm, yaw):
    """For U in the cone and any yaw: body z = U/|U| (1e-12), yaw as asked."""
    u = tilted(theta, azimuth, norm)
    cmd = hold(u, yaw)
    unit = u / np.linalg.norm(u)
    np.testing.assert_allclose(body_z(cmd), unit, atol=1e-12)
    q_world_flu = q_world_flu_from_q_ned_frd(cmd.q_ned_frd)
    np.testing.assert_allclose(q_rotate(q_world_flu, [0, 0, 1]), unit, atol=1e-12)
    # FRD "up" is -z: the same axis, seen in NED.
    np.testing.assert_allclose(
        q_rotate(cmd.q_ned_frd, [0, 0, -1]), ned_from_world(unit), atol=1e-12
    )
    assert math.cos(cmd.yaw - yaw) == pytest.approx(1.0, abs=1e-12)
    yaw_from_q = euler_zyx_from_q(q_world_flu)[2]
    assert math.cos(yaw_from_q - yaw) == pytest.approx(1.0, abs=1e-12)
    assert cmd.thrust_n == pytest.approx(MASS * norm)


@given(
    u=st.tuples(*[st.floats(-10, 10, allow_nan=False)] * 3),
    yaw=st.floats(-math.pi, math.pi),
)
def test_equations_hold_for_any_direction(u, yaw):
    """3.17 and 3.20 put body z along any nonzero U, even below the horizon."""
    u = np.array(u)
    assume(np.linalg.norm(u) > 1e-3)
    unit = u / np.linalg.norm(u)
    along_left = -unit[0] * math.sin(yaw) + unit[1] * math.cos(yaw)
    assume(abs(along_left) < 0.999)  # away from roll = +-90 deg
    roll, pitch = attitude_from_thrust(u, yaw)
    z = q_rotate(q_from_euler_zyx(roll, pitch, yaw), [0, 0, 1])
    np.testing.assert_allclose(z, unit, atol=1e-9)


def test_thrust_is_mass_times_norm():
    """thrust_n = mass * |U|, independent of direction and mode."""
    u = np.array([1.0, -2.0, 9.0])
    for mode in YawMode:
        cmd = attitude_command(u, mode, 0.3, -0.2, [1, 0, 0], 0.029)
        assert cmd.thrust_n == pytest.approx(0.029 * np.linalg.norm(u))


def test_zero_thrust_is_refused():
    """A zero U has no direction."""
    with pytest.raises(ValueError, match="no direction"):
        hold(ZERO, 0.0)


@pytest.mark.parametrize(
    ("velocity", "expected"),
    [
        ([1.0, 0.0, 0.0], 0.0),
        ([0.0, 2.0, -1.0], math.pi / 2),
        ([-1.0, -1.0, 0.0], -3 * math.pi / 4),
        ([-1.0, 0.0, 0.0], math.pi),
        ([-1.0, -0.0, 0.0], math.pi),
    ],
)
def test_travel_faces_the_horizontal_velocity(velocity, expected):
    """TRAVEL yaw is atan2(v_y, v_x), wrapped to (-pi, pi]."""
    assert travel_yaw(velocity, 1.0) == pytest.approx(expected)
    cmd = attitude_command([0, 0, 9.81], YawMode.TRAVEL, 1.0, 0.0, velocity, MASS)
    assert cmd.yaw == pytest.approx(expected)
    assert cmd.type_mask == TYPE_MASK_ATTITUDE and cmd.body_yaw_rate_frd is None


def test_travel_holds_the_previous_yaw_when_slow():
    """Below MIN_TRAVEL_SPEED horizontally, the last travel yaw is kept."""
    commander = AttitudeCommander(YawMode.TRAVEL, MASS)
    up = [0, 0, 9.81]
    assert commander.command(up, 0.7, ZERO).yaw == pytest.approx(0.7)
    assert commander.command(up, 0.0, [0, 1.0, 0]).yaw == pytest.approx(math.pi / 2)
    slow = [0.9 * MIN_TRAVEL_SPEED, 0, 5.0]  # fast vertically does not count
    assert commander.command(up, 0.0, slow).yaw == pytest.approx(math.pi / 2)
    assert commander.command(up, 0.0, [-0.5, 0, 0]).yaw == pytest.approx(math.pi)
    assert commander.command(up, 0.0, ZERO).yaw == pytest.approx(math.pi)
    assert travel_yaw([0.05, 0.05, 0], 7.0) == pytest.approx(7.0 - 2 * math.pi)


def test_vehicle_mode_uses_current_yaw_and_commands_zero_yaw_rate():
    """VEHICLE: roll/pitch at the vehicle's yaw, yaw rate 0, mask 3."""
    u, current = tilted(0.3, 1.0), 1.0 + 0.25
    cmd = attitude_command(u, YawMode.VEHICLE, 99.0, current, ZERO, MASS)
    assert cmd.type_mask == TYPE_MASK_YAW_RATE
    assert cmd.body_yaw_rate_frd == 0.0
    assert cmd.yaw == pytest.approx(current)
    assert (cmd.roll, cmd.pitch) == pytest.approx(attitude_from_thrust(u, current))
    np.testing.assert_allclose(body_z(cmd), u / np.linalg.norm(u), atol=1e-12)
    for mode in (YawMode.HOLD, YawMode.TRAVEL):
        other = attitude_command(u, mode, 0.0, current, ZERO, MASS)
        assert other.type_mask == TYPE_MASK_ATTITUDE
        assert other.body_yaw_rate_frd is None


def test_hold_commander_needs_a_yaw():
    """HOLD without a yaw is refused; with one it holds it."""
    with pytest.raises(ValueError, match="yaw_hold"):
        AttitudeCommander(YawMode.HOLD, MASS)
    cmd = AttitudeCommander(YawMode.HOLD, MASS, yaw_hold=-0.4).command(
        [0, 0, 9.81], 2.0, [1, 1, 0]
    )
    assert cmd.yaw == pytest.approx(-0.4)


def test_quaternion_is_unit_with_nonnegative_w():
    """The MAVLink quaternion is normalised and sign-fixed (w >= 0)."""
    for yaw in np.linspace(-math.pi, math.pi, 13):
        q = hold(tilted(0.5, 2.0), float(yaw)).q_ned_frd
        assert np.linalg.norm(q) == pytest.approx(1.0) and q[0] >= 0
