"""Property tests of the protocol conventions: quaternions, frames, thrust, modes."""

import math

import numpy as np
import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

from protocol.frames import (
    R_FRD_FROM_FLU,
    R_NED_FROM_WORLD,
    flu_from_frd,
    frd_from_flu,
    ned_from_world,
    q_ned_frd_from_q_world_flu,
    q_world_flu_from_q_ned_frd,
    world_from_ned,
    wrap_pi,
    yaw_ned_from_yaw_world,
    yaw_world_from_yaw_ned,
)
from protocol.modes import (
    BaseMode,
    LandedState,
    MavState,
    Px4AutoSubMode,
    Px4MainMode,
    base_mode_for,
    mode_name,
    px4_custom_mode,
    px4_mode_from_custom,
)
from protocol.quaternion import (
    euler_zyx_from_q,
    q_angle_between,
    q_conjugate,
    q_from_euler_zyx,
    q_from_rotation_matrix,
    q_multiply,
    q_normalize,
    q_rotate,
    rotation_matrix_from_q,
)
from protocol.thrust import (
    LEGACY_THRUST_FULL,
    legacy_thrust_from_normalized,
    normalized_from_legacy_thrust,
)

ATOL = 1e-9

finite = st.floats(-1e3, 1e3, allow_nan=False)
vectors = arrays(np.float64, 3, elements=finite)
vector_batches = arrays(
    np.float64, st.tuples(st.integers(1, 5), st.just(3)), elements=finite
)
angles = st.floats(-math.pi, math.pi)
away_from_lock = st.floats(-1.5, 1.5)  # |pitch| < 86°


@st.composite
def unit_quaternions(draw: st.DrawFn) -> np.ndarray:
    """A unit quaternion, either sign, from a non-degenerate 4-vector."""
    q = draw(arrays(np.float64, 4, elements=st.floats(-1, 1)))
    assume(np.linalg.norm(q) > 1e-3)
    return q_normalize(q)


def same_attitude(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two quaternions are the same rotation (q and -q are)."""
    return q_angle_between(a, b) < 1e-7


def angle_close(a: float, b: float, tol: float = 1e-7) -> bool:
    """Whether two angles agree modulo 2π."""
    return abs(wrap_pi(a - b)) < tol


# Quaternions


@given(unit_quaternions(), unit_quaternions(), vectors)
def test_multiply_composes_rotations(a, b, v):
    expected = q_rotate(a, q_rotate(b, v))
    np.testing.assert_allclose(q_rotate(q_multiply(a, b), v), expected, atol=1e-9)


@given(unit_quaternions())
def test_conjugate_is_the_inverse(q):
    np.testing.assert_allclose(q_multiply(q, q_conjugate(q)), [1, 0, 0, 0], atol=ATOL)


@given(unit_quaternions(), vectors)
def test_rotate_agrees_with_rotation_matrix(q, v):
    np.testing.assert_allclose(q_rotate(q, v), rotation_matrix_from_q(q) @ v, atol=1e-9)


@given(unit_quaternions(), vectors)
def test_rotate_is_q_v_qstar(q, v):
    pure = np.concatenate([[0.0], v])
    sandwich = q_multiply(q_multiply(q, pure), q_conjugate(q))
    np.testing.assert_allclose(sandwich[1:], q_rotate(q, v), atol=1e-9)
    assert abs(sandwich[0]) < 1e-9


@given(unit_quaternions())
def test_rotation_matrix_round_trip(q):
    r = rotation_matrix_from_q(q)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=ATOL)
    assert np.linalg.det(r) == pytest.approx(1.0)
    q2 = q_from_rotation_matrix(r)
    assert q2[0] >= 0.0
    assert same_attitude(q, q2)
    np.testing.assert_allclose(rotation_matrix_from_q(q2), r, atol=ATOL)


def test_rotation_matrix_batches_and_rejects_non_rotations():
    qs = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0.6, 0.8]])
    rs = rotation_matrix_from_q(qs)
    assert rs.shape == (3, 3, 3)
    np.testing.assert_allclose(q_from_rotation_matrix(rs), qs, atol=ATOL)
    with pytest.raises(ValueError, match="rotation"):
        q_from_rotation_matrix(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ValueError, match="shape"):
        q_from_rotation_matrix(np.eye(4))


@given(away_from_lock, away_from_lock, angles)
def test_euler_round_trip_away_from_gimbal_lock(roll, pitch, yaw):
    roll = roll * 2  # roll in ±3 rad
    q = q_from_euler_zyx(roll, pitch, yaw)
    assert np.linalg.norm(q) == pytest.approx(1.0)
    r2, p2, y2 = euler_zyx_from_q(q)
    assert angle_close(r2, roll) and p2 == pytest.approx(pitch)
    assert angle_close(y2, yaw)


@given(angles, away_from_lock, angles)
def test_euler_is_rz_ry_rx(roll, pitch, yaw):
    def rot(axis: int, angle: float) -> np.ndarray:
        q = np.zeros(4)
        q[0], q[axis + 1] = math.cos(angle / 2), math.sin(angle / 2)
        return q

    expected = q_multiply(q_multiply(rot(2, yaw), rot(1, pitch)), rot(0, roll))
    np.testing.assert_allclose(q_from_euler_zyx(roll, pitch, yaw), expected, atol=ATOL)


@given(angles, angles, st.sampled_from([-1.0, 1.0]))
def test_euler_at_gimbal_lock_is_finite_and_consistent(roll, yaw, side):
    pitch = side * math.pi / 2
    q = q_from_euler_zyx(roll, pitch, yaw)
    r2, p2, y2 = euler_zyx_from_q(q)
    assert all(math.isfinite(a) for a in (r2, p2, y2))
    assert p2 == pytest.approx(pitch)
    assert same_attitude(q_from_euler_zyx(r2, p2, y2), q)


@given(unit_quaternions())
@example(q_normalize([7.07106781e-10, 7.07106781e-01, 0.0, 7.07106781e-01]))
def test_euler_from_any_quaternion_reproduces_it(q):
    roll, pitch, yaw = euler_zyx_from_q(q)
    assert -math.pi / 2 <= pitch <= math.pi / 2
    assert same_attitude(q_from_euler_zyx(roll, pitch, yaw), q)


@given(angles, angles, st.integers(3, 16), st.sampled_from([-1.0, 1.0]))
def test_euler_near_gimbal_lock_reproduces_the_attitude(roll, yaw, digits, side):
    pitch = side * (math.pi / 2 - 10.0**-digits)
    q = q_from_euler_zyx(roll, pitch, yaw)
    r2, p2, y2 = euler_zyx_from_q(q)
    assert p2 == pytest.approx(pitch, abs=1e-12)
    assert same_attitude(q_from_euler_zyx(r2, p2, y2), q)


@given(unit_quaternions(), unit_quaternions())
def test_angle_between_is_sign_invariant_and_matches_matrices(a, b):
    angle = q_angle_between(a, b)
    assert angle == pytest.approx(q_angle_between(-a, b), abs=1e-9)
    assert 0.0 <= angle <= math.pi + 1e-12
    r = rotation_matrix_from_q(a).T @ rotation_matrix_from_q(b)
    cos = np.clip((np.trace(r) - 1) / 2, -1, 1)
    assert math.cos(angle) == pytest.approx(cos, abs=1e-9)


@pytest.mark.parametrize(
    "bad", [[0, 0, 0, 0], [math.nan, 0, 0, 1], [math.inf, 0, 0, 0]]
)
def test_normalize_names_the_bad_value(bad):
    with pytest.raises(ValueError, match="quaternion"):
        q_normalize(bad)


# Frames


@given(vectors)
def test_ned_world_round_trip_and_axes(v):
    np.testing.assert_array_equal(world_from_ned(ned_from_world(v)), v)
    np.testing.assert_array_equal(ned_from_world(v), R_NED_FROM_WORLD @ v)


@given(vector_batches)
def test_vector_conversions_accept_batches(vs):
    np.testing.assert_array_equal(ned_from_world(vs), vs @ R_NED_FROM_WORLD.T)
    np.testing.assert_array_equal(frd_from_flu(vs), vs @ R_FRD_FROM_FLU.T)
    np.testing.assert_array_equal(flu_from_frd(frd_from_flu(vs)), vs)


def test_named_axes():
    east, north, up = np.eye(3)
    np.testing.assert_array_equal(ned_from_world(east), [0, 1, 0])
    np.testing.assert_array_equal(ned_from_world(north), [1, 0, 0])
    np.testing.assert_array_equal(ned_from_world(up), [0, 0, -1])
    np.testing.assert_array_equal(frd_from_flu([0, 1, 0]), [0, -1, 0])  # left
    with pytest.raises(ValueError, match="shape"):
        ned_from_world([1, 2])


@given(vectors)
def test_frd_flu_round_trip(v):
    np.testing.assert_array_equal(flu_from_frd(frd_from_flu(v)), v)


@given(unit_quaternions())
def test_attitude_round_trip_is_exact(q):
    q_ned = q_ned_frd_from_q_world_flu(q)
    assert np.linalg.norm(q_ned) == pytest.approx(1.0)
    np.testing.assert_allclose(q_world_flu_from_q_ned_frd(q_ned), q, atol=1e-15)
    np.testing.assert_allclose(
        q_ned_frd_from_q_world_flu(q_world_flu_from_q_ned_frd(q)), q, atol=1e-15
    )


@given(unit_quaternions(), vectors)
def test_attitude_conversion_maps_the_same_physical_vector(q, v_flu):
    """A body vector lands on the same physical vector in both frame pairs."""
    v_world = q_rotate(q, v_flu)
    v_ned = q_rotate(q_ned_frd_from_q_world_flu(q), frd_from_flu(v_flu))
    np.testing.assert_allclose(v_ned, ned_from_world(v_world), atol=1e-9)


@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4), angles)
def test_attitude_conversion_in_euler_angles(roll, pitch, yaw):
    ned = euler_zyx_from_q(
        q_ned_frd_from_q_world_flu(q_from_euler_zyx(roll, pitch, yaw))
    )
    assert angle_close(ned[0], roll)
    assert ned[1] == pytest.approx(-pitch)
    assert angle_close(ned[2], yaw_ned_from_yaw_world(yaw))


def test_level_east_facing_vehicle_has_ned_yaw_plus_90_degrees():
    q_ned = q_ned_frd_from_q_world_flu([1.0, 0, 0, 0])
    np.testing.assert_allclose(q_ned, q_from_euler_zyx(0, 0, math.pi / 2), atol=ATOL)
    assert euler_zyx_from_q(q_ned) == pytest.approx((0, 0, math.pi / 2))


@given(st.floats(0.01, 1.5), angles)
def test_nose_up_in_world_is_positive_ned_pitch(tilt, yaw):
    # Nose up is a negative rotation about FLU +y (left): x turns towards +z.
    q_world = q_from_euler_zyx(0.0, -tilt, yaw)
    assert q_rotate(q_world, [1, 0, 0])[2] > 0  # the nose points up in world
    q_ned = q_ned_frd_from_q_world_flu(q_world)
    assert q_rotate(q_ned, [1, 0, 0])[2] < 0  # and up is -z in NED
    roll, pitch, _ = euler_zyx_from_q(q_ned)
    assert pitch == pytest.approx(tilt) and roll == pytest.approx(0, abs=1e-9)


@given(st.floats(0.01, 1.5), angles)
def test_right_side_down_is_positive_ned_roll(tilt, yaw):
    q_world = q_from_euler_zyx(tilt, 0.0, yaw)
    assert q_rotate(q_world, [0, -1, 0])[2] < 0  # right side (-y FLU) is down
    q_ned = q_ned_frd_from_q_world_flu(q_world)
    assert q_rotate(q_ned, [0, 1, 0])[2] > 0  # right (+y FRD) has +z NED: down
    roll, pitch, _ = euler_zyx_from_q(q_ned)
    assert roll == pytest.approx(tilt) and pitch == pytest.approx(0, abs=1e-9)


@given(angles)
def test_thrust_direction_points_up_when_level(yaw):
    q_world = q_from_euler_zyx(0.0, 0.0, yaw)
    thrust_flu = np.array([0.0, 0.0, 1.0])
    thrust_frd = frd_from_flu(thrust_flu)
    np.testing.assert_array_equal(thrust_frd, [0, 0, -1])
    np.testing.assert_allclose(q_rotate(q_world, thrust_flu), [0, 0, 1], atol=ATOL)
    q_ned = q_ned_frd_from_q_world_flu(q_world)
    np.testing.assert_allclose(q_rotate(q_ned, thrust_frd), [0, 0, -1], atol=ATOL)


@given(st.floats(-100, 100))
def test_yaw_conversion_round_trip_and_range(psi):
    ned = yaw_ned_from_yaw_world(psi)
    assert -math.pi < ned <= math.pi
    assert angle_close(ned, math.pi / 2 - psi, 1e-9)
    assert angle_close(yaw_world_from_yaw_ned(ned), psi, 1e-9)


@given(st.floats(-1e6, 1e6))
def test_wrap_pi_range(angle):
    wrapped = wrap_pi(angle)
    assert -math.pi < wrapped <= math.pi
    assert math.cos(wrapped) == pytest.approx(math.cos(angle), abs=1e-9)
    assert math.sin(wrapped) == pytest.approx(math.sin(angle), abs=1e-9)


def test_wrap_pi_edges():
    assert wrap_pi(math.pi) == math.pi
    assert wrap_pi(-math.pi) == math.pi
    assert wrap_pi(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_pi(-1e-17) == -1e-17
    assert yaw_ned_from_yaw_world(0.0) == pytest.approx(math.pi / 2)


# Thrust


@given(st.integers(0, LEGACY_THRUST_FULL))
def test_legacy_thrust_round_trip(u):
    assert legacy_thrust_from_normalized(normalized_from_legacy_thrust(u)) == u


@given(st.floats(0.0, 1.0))
def test_normalized_thrust_round_trip(t):
    u = legacy_thrust_from_normalized(t)
    assert 0 <= u <= LEGACY_THRUST_FULL
    assert abs(normalized_from_legacy_thrust(u) - t) <= 0.5 / LEGACY_THRUST_FULL


@given(st.floats(allow_nan=False))
def test_thrust_is_clipped(t):
    u = legacy_thrust_from_normalized(t)
    assert isinstance(u, int) and 0 <= u <= LEGACY_THRUST_FULL
    if t >= 1.0:
        assert u == LEGACY_THRUST_FULL
    if t <= 0.0:
        assert u == 0


def test_thrust_edges():
    assert LEGACY_THRUST_FULL == 60000
    assert legacy_thrust_from_normalized(1.0) == 60000
    assert legacy_thrust_from_normalized(0.5) == 30000
    assert legacy_thrust_from_normalized(math.inf) == 60000
    assert legacy_thrust_from_normalized(-0.2) == 0
    assert normalized_from_legacy_thrust(45000) == 0.75
    assert normalized_from_legacy_thrust(65535) == 1.0  # the firmware cap
    with pytest.raises(ValueError, match="NaN"):
        legacy_thrust_from_normalized(math.nan)
    for bad in (-1, 65536):
        with pytest.raises(ValueError, match="outside"):
            normalized_from_legacy_thrust(bad)
    with pytest.raises(TypeError):
        normalized_from_legacy_thrust(0.5)


# Modes


def test_px4_custom_mode_examples():
    assert px4_custom_mode(Px4MainMode.OFFBOARD) == 393216 == 0x00060000
    loiter = px4_custom_mode(Px4MainMode.AUTO, Px4AutoSubMode.LOITER)
    assert loiter == 50593792 == 0x03040000
    assert mode_name(393216) == "OFFBOARD"
    assert mode_name(loiter) == "AUTO.LOITER"
    assert mode_name(px4_custom_mode(4, 6)) == "AUTO.LAND"
    assert mode_name(px4_custom_mode(3)) == "POSCTL"
    assert px4_mode_from_custom(loiter) == (Px4MainMode.AUTO, Px4AutoSubMode.LOITER)


ALL_MODES = [(m, 0) for m in Px4MainMode if m is not Px4MainMode.AUTO] + [
    (Px4MainMode.AUTO, s) for s in Px4AutoSubMode
]


@pytest.mark.parametrize(("main", "sub"), ALL_MODES)
def test_px4_mode_round_trip_and_pymavlink_agrees(main, sub):
    custom = px4_custom_mode(main, sub)
    assert px4_mode_from_custom(custom) == (main, sub)
    name = mode_name(custom)
    theirs = mavutil.interpret_px4_mode(0, custom)  # pymavlink does not name READY
    expected = "UNKNOWN" if sub == Px4AutoSubMode.READY else name.removeprefix("AUTO.")
    assert theirs == expected


@pytest.mark.parametrize(
    "custom",
    [0, 9 << 16, 4 << 16, 7 << 24 | 4 << 16, 1 << 24 | 6 << 16, 1, -1, 1 << 32],
)
def test_unknown_custom_modes_raise(custom):
    with pytest.raises(ValueError):
        px4_mode_from_custom(custom)
    with pytest.raises(ValueError):
        mode_name(custom)


def test_invalid_pairs_raise():
    with pytest.raises(ValueError, match="sub-mode"):
        px4_custom_mode(Px4MainMode.AUTO)
    with pytest.raises(ValueError, match="sub-mode"):
        px4_custom_mode(Px4MainMode.OFFBOARD, 3)
    with pytest.raises(ValueError, match="main mode"):
        base_mode_for(0, armed=False)


@given(st.sampled_from(list(Px4MainMode)), st.booleans())
def test_base_mode_is_armed_exactly_when_armed(main, armed):
    base = base_mode_for(main, armed)
    assert bool(base & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) == armed
    assert base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert base_mode_for(main, True) == base_mode_for(main, False) | 128


def test_base_modes_match_pymavlink_px4_map():
    for name, (base, main, _sub) in mavutil.px4_map.items():
        if main in set(Px4MainMode):
            assert base_mode_for(main, armed=False) == base, name
    assert base_mode_for(Px4MainMode.AUTO, armed=False) == 29  # disarmed Hold


def test_px4_numbers_match_pymavlink():
    for mode in Px4MainMode:
        assert getattr(mavutil, f"PX4_CUSTOM_MAIN_MODE_{mode.name}") == mode
    for sub in Px4AutoSubMode:
        assert getattr(mavutil, f"PX4_CUSTOM_SUB_MODE_AUTO_{sub.name}") == sub


BASE_MODE_NAMES = {
    "CUSTOM_MODE_ENABLED": "CUSTOM_MODE_ENABLED",
    "TEST": "TEST_ENABLED",
    "AUTO": "AUTO_ENABLED",
    "GUIDED": "GUIDED_ENABLED",
    "STABILIZE": "STABILIZE_ENABLED",
    "HIL": "HIL_ENABLED",
    "MANUAL_INPUT": "MANUAL_INPUT_ENABLED",
    "SAFETY_ARMED": "SAFETY_ARMED",
}


def test_mavlink_enums_match_pymavlink():
    assert {f.name for f in BaseMode} == set(BASE_MODE_NAMES)
    for flag in BaseMode:
        assert getattr(mavlink, f"MAV_MODE_FLAG_{BASE_MODE_NAMES[flag.name]}") == flag
    for state in MavState:
        assert getattr(mavlink, f"MAV_STATE_{state.name}") == state
    for landed in LandedState:
        assert getattr(mavlink, f"MAV_LANDED_STATE_{landed.name}") == landed
    # and nothing of pymavlink's enums is missing here
    assert len(MavState) == mavlink.MAV_STATE_ENUM_END
    assert len(LandedState) == mavlink.MAV_LANDED_STATE_ENUM_END
    assert max(BaseMode) + 1 == mavlink.MAV_MODE_FLAG_ENUM_END
