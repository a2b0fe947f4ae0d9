"""The guidance setpoint as cflib's send_setpoint arguments (flight.legacy_setpoint).

Checked against a closed form (thesis eqs. 3.17 and 3.20 at the vehicle's
current yaw: the tilt the Crazyflie must apply in its own heading) and
against the emulator's own MAVLink-to-legacy mapping
(``sitl/px4/setpoint_bridge.py``), which a SET_ATTITUDE_TARGET of the same
setpoint takes: the same packet at the same yaw, whichever link it went by.
"""

import math

import numpy as np
import pytest

from offboard.flight.link.legacy_setpoint import (
    YAW_GAIN,
    YAW_RATE_LIMIT_DEG_S,
    cflib_setpoint,
    tilt_at_yaw,
)
from offboard.guidance.attitude import YawMode, attitude_command, attitude_from_thrust
from offboard.guidance.step import Setpoint
from protocol.frames import wrap_pi, yaw_ned_from_yaw_world
from protocol.quaternion import euler_zyx_from_q
from sitl.px4.setpoint_bridge import AttitudeTarget, legacy_setpoint

MASS = 0.019


def setpoint(u_world, yaw_target: float, thrust: float = 0.6, mode=YawMode.HOLD):
    """What guidance sends for specific force ``u_world`` at ``yaw_target``."""
    att = attitude_command(u_world, mode, yaw_target, yaw_target, np.zeros(3), MASS)
    return Setpoint(att.q_ned_frd, thrust, att.type_mask,
                    att.body_yaw_rate_frd or 0.0, np.asarray(u_world, float),
                    np.zeros(3), False)  # fmt: skip


def random_cases(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        tilt = rng.uniform(0, math.radians(40))
        azimuth = rng.uniform(-math.pi, math.pi)
        s, c = math.sin(tilt), math.cos(tilt)
        u = 9.81 * np.array([s * math.cos(azimuth), s * math.sin(azimuth), c])
        yield u, rng.uniform(-math.pi, math.pi), rng.uniform(-0.6, 0.6), rng.random()


def test_roll_and_pitch_are_eqs_3_17_and_3_20_at_the_current_yaw():
    """The tilt is the thrust direction's at the vehicle's yaw, whatever the yaw.

    + roll right side down, + pitch nose down (cflib's signs).
    """
    for u, yaw_target, yaw_error, thrust in random_cases(200):
        yaw_now = yaw_target + yaw_error
        out = cflib_setpoint(setpoint(u, yaw_target, thrust), yaw_now)
        gamma, beta = attitude_from_thrust(u, yaw_now)
        assert out.roll_deg == pytest.approx(math.degrees(gamma), abs=1e-9)
        assert out.pitch_deg == pytest.approx(math.degrees(beta), abs=1e-9)
        rate = -math.degrees(YAW_GAIN * wrap_pi(yaw_target - yaw_now))  # cw +
        limit = YAW_RATE_LIMIT_DEG_S
        assert out.yaw_rate_deg_s == pytest.approx(max(-limit, min(limit, rate)))
        assert out.thrust == round(thrust * 60000)


def test_signs_forward_is_nose_down_right_is_right_side_down():
    east, south = np.array([2.0, 0.0, 9.81]), np.array([0.0, -2.0, 9.81])
    facing_east = 0.0  # world yaw
    assert cflib_setpoint(setpoint(east, facing_east), facing_east).pitch_deg > 0
    right = cflib_setpoint(setpoint(south, facing_east), facing_east)
    assert right.roll_deg > 0 and abs(right.pitch_deg) < 1e-9
    turn = cflib_setpoint(setpoint(east, -0.2), facing_east)  # target clockwise
    assert turn.yaw_rate_deg_s == pytest.approx(math.degrees(YAW_GAIN * 0.2))


def test_the_same_packet_as_the_emulators_mavlink_bridge():
    """SET_ATTITUDE_TARGET of the setpoint through sitl's bridge: the same packet.

    At the yaw of the setpoint exactly the same roll, pitch (the wire's,
    negated by cflib), yaw rate and thrust; at another yaw the same yaw rate
    (the bridge tilts at the setpoint's yaw, this at the vehicle's).
    """
    for u, yaw_target, yaw_error, thrust in random_cases(200, seed=11):
        for yaw_now in (yaw_target, yaw_target + yaw_error):
            sp = setpoint(u, yaw_target, thrust)
            ours = cflib_setpoint(sp, yaw_now)
            target = AttitudeTarget(tuple(sp.q_ned_frd), (0.0, 0.0, 0.0),
                                    sp.thrust, sp.type_mask)  # fmt: skip
            bridge = legacy_setpoint(target, yaw_ned_from_yaw_world(yaw_now))
            assert ours.yaw_rate_deg_s == pytest.approx(bridge.yaw_rate_deg_s)
            assert ours.thrust == bridge.thrust
            if yaw_now == yaw_target:
                assert ours.roll_deg == pytest.approx(bridge.roll_deg, abs=1e-9)
                assert ours.pitch_deg == pytest.approx(-bridge.pitch_deg, abs=1e-9)


def test_the_vehicle_yaw_mode_sends_its_body_yaw_rate():
    u = np.array([1.0, -1.0, 9.81])
    sp = setpoint(u, 0.4, mode=YawMode.VEHICLE)
    out = cflib_setpoint(sp, 0.4)
    assert out.yaw_rate_deg_s == 0.0
    target = AttitudeTarget(tuple(sp.q_ned_frd), (0.0, 0.0, 0.0), sp.thrust,
                            sp.type_mask)  # fmt: skip
    assert legacy_setpoint(target, yaw_ned_from_yaw_world(0.4)).yaw_rate_deg_s == 0.0


def test_at_the_setpoints_yaw_the_tilt_is_the_quaternions_euler_angles():
    for u, yaw_target, _, _ in random_cases(50, seed=3):
        q = setpoint(u, yaw_target).q_ned_frd
        roll, pitch, yaw = euler_zyx_from_q(q)
        assert tilt_at_yaw(q, yaw) == pytest.approx((roll, pitch), abs=1e-9)


def test_idle_is_zero_and_bad_values_are_refused():
    level = setpoint(np.array([0.0, 0.0, 9.81]), 1.0, thrust=0.0)
    out = cflib_setpoint(level, 1.0)
    assert (out.roll_deg, out.pitch_deg, out.thrust) == (0.0, 0.0, 0)
    assert abs(out.yaw_rate_deg_s) < 1e-9
    with pytest.raises(ValueError, match="NaN"):
        cflib_setpoint(setpoint(np.array([0.0, 0.0, 9.81]), 0.0, math.nan), 0.0)
    with pytest.raises(ValueError, match="vehicle yaw"):
        cflib_setpoint(level, math.inf)
    bad = Setpoint(np.array([1.0, 1.0, 0.0, 0.0]), 0.5, 7, 0.0, np.zeros(3),
                   np.zeros(3), False)  # fmt: skip
    with pytest.raises(ValueError, match="unit quaternion"):
        cflib_setpoint(bad, 0.0)
    assert cflib_setpoint(setpoint(np.array([0, 0, 9.81]), 0, 1.7), 0).thrust == 60000
