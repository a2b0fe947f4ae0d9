"""One guidance step end to end: tracking, attitude, thrust map, adaptation."""

import math

import numpy as np

import offboard
from offboard.flight_plan import Reference
from offboard.guidance.estimation import Estimate
from offboard.guidance.step import Guidance
from offboard.guidance.thrust_map import load_thrust_map
from protocol.frames import q_world_flu_from_q_ned_frd
from protocol.quaternion import q_rotate

G = np.array([0.0, 0.0, -9.81])


def estimate(t, pos, vel) -> Estimate:
    z = np.zeros(3)
    return Estimate(t, pos.copy(), vel.copy(), z + 1e-3, z + 1e-2, 0.0, False, True,
                    1, 0)  # fmt: skip


def fly_circle(efficiency: float, adaptive: bool = True) -> float:
    """Point mass making ``efficiency`` of the commanded force; late error (m).

    The whole chain runs: tracking, eqs. 3.17/3.20 to a NED/FRD quaternion,
    the thrust map to normalized thrust, and back to a force along body z.
    """
    vehicle = offboard.load_mission("table_4_2").vehicle
    tmap = load_thrust_map("cf1-2014")
    guidance = Guidance(vehicle, tmap, adaptive_thrust=adaptive)
    dt, w, r = 0.01, 1.5, 1.0
    pos, vel = np.array([r, 0.0, 1.0]), np.array([0.0, r * w, 0.0])
    errors = []
    for k in range(3000):
        t = k * dt
        c, s = math.cos(w * t), math.sin(w * t)
        ref_pos = np.array([r * c, r * s, 1.0])
        ref_vel = np.array([-r * w * s, r * w * c, 0.0])
        ref_u = np.array([-r * w * w * c, -r * w * w * s, 0.0]) - G
        ref = Reference(ref_pos, ref_vel, ref_u, "mission")
        sp = guidance.step(t, ref, estimate(t, pos, vel), 0.0)
        force = tmap.force_from_command(sp.thrust * 60000) * efficiency
        up = q_rotate(q_world_flu_from_q_ned_frd(sp.q_ned_frd), [0.0, 0.0, 1.0])
        acc = force / vehicle.mass * up + G
        if t > 20:
            errors.append(np.linalg.norm(ref_pos - pos))
        pos, vel = pos + vel * dt + 0.5 * acc * dt * dt, vel + acc * dt
    return float(np.max(errors))


def test_the_chain_tracks_a_circle():
    """Ideal vehicle and map: the whole chain holds a 1 m circle to 3 mm.

    What remains is the 10 ms hold of a turning acceleration.
    """
    assert fly_circle(1.0) < 3e-3


def test_adaptive_thrust_removes_most_of_a_weak_maps_lateral_lag():
    """10 % less force than mapped: the z integral's scale corrects x/y too."""
    plain, adaptive = fly_circle(0.9, adaptive=False), fly_circle(0.9)
    assert plain > 0.02  # the lag the adaptation removes: 10 % of 2.25 m/s^2 / kp
    assert adaptive < 0.3 * plain


def test_idle_is_level_zero_thrust():
    """On the ground the runner streams level attitude at zero thrust."""
    vehicle = offboard.load_mission("table_4_2").vehicle
    sp = Guidance(vehicle, load_thrust_map("cf1-2014")).idle(0.3)
    assert sp.thrust == 0.0
    up = q_rotate(q_world_flu_from_q_ned_frd(sp.q_ned_frd), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
