"""The firmware's tick semantics (realism ``firmware``; crazyflie.md §14b, §14.3).

cf21: the controller and mixer against an independent float32 statement of the
firmware (`sitl_firmware_reference`) on random input sequences, every tick: equal
within 1 count, and without the semantics the differences are full range.
cf1-2014: the angle loop's 1/500 s time step at 250 Hz halves its integral
gain; the 10° roll step then matches the notes' 2014 figures (488 ms rise,
6.0 % overshoot; ours before: 430 ms, 10.3 %).
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from scipy import signal
from sitl_firmware_reference import RefController, ref_mix

from sitl.firmware.attitude_controller import AttitudeController, f32
from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.mixer import mix_x_legacy
from sitl.firmware.thrust_map import hover_command
from sitl.physics.realism import Realism
from sitl.profile import load_profile
from sitl.vehicle import Vehicle


def random_inputs(seed: int, ticks: int = 3000):
    """Per-tick controller inputs, float32-representable, with odd-tick blips."""
    rng = random.Random(seed)
    thrust, sp, att, gyro = 40000.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0] * 3
    out = []
    for _ in range(ticks):
        u = rng.random()
        if u < 0.03:
            thrust = 0.0  # a zero-thrust blip, on any tick
        elif u < 0.10:
            thrust = float(rng.randrange(1000, 60001))
        if rng.random() < 0.05:
            sp = [rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(-200, 200)]
        att = [a + rng.gauss(0.0, 0.5) for a in att]
        att[2] = math.remainder(att[2], 360.0)
        gyro = [0.9 * g + rng.gauss(0.0, 30.0) for g in gyro]
        out.append((thrust, *map(f32, sp), tuple(map(f32, att)), tuple(map(f32, gyro))))
    return out


def compare(seed: int, semantics: bool) -> tuple[int, float]:
    """Largest count difference and the share of equal ticks, outputs and motors."""
    p = load_profile("cf21")
    ctrl = AttitudeController(
        p.controller, p.rates, p.realism.firmware if semantics else None
    )
    ref = RefController()
    worst, equal, total = 0, 0, 0
    for step, (thrust, r, pi, y, att, gyro) in enumerate(random_inputs(seed), 1):
        ctrl.update(step, thrust, (r, pi, y), att, gyro)
        ours_out = (ctrl.roll_out, ctrl.pitch_out, ctrl.yaw_out)
        ref_out = ref.tick(step, thrust, r, pi, y, att, gyro)
        ours_m = mix_x_legacy(ctrl.thrust, *ours_out, 0) if ctrl.thrust else (0,) * 4
        ref_m = ref_mix(ref.thrust, *ref_out) if ref.thrust else (0,) * 4
        ours, theirs = ours_out + ours_m, ref_out + ref_m
        d = max(abs(a - b) for a, b in zip(ours, theirs, strict=True))
        worst = max(worst, d)
        equal += d == 0
        total += 1
    return worst, equal / total


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_cf21_controller_equals_the_firmware_on_random_inputs(seed):
    worst, share = compare(seed, semantics=True)
    assert worst <= 1
    assert share >= 0.99


def test_without_the_semantics_random_inputs_differ_by_full_range():
    results = [compare(seed, semantics=False) for seed in (1, 2, 3)]
    assert max(w for w, _ in results) > 1000
    assert min(s for _, s in results) < 0.99


def test_thrust_is_latched_on_attitude_ticks():
    p = load_profile("cf21")
    ctrl = AttitudeController(p.controller, p.rates, p.realism.firmware)
    level = (0.0, 0.0, 0.0)
    ctrl.update(2, 30000.0, level, level, level)
    ctrl.update(3, 0.0, level, level, level)  # an odd-tick zero: not seen
    assert ctrl.thrust == 30000.0
    ctrl.update(4, 0.0, level, level, level)
    assert ctrl.thrust == 0.0


def test_rate_pid_reset_sees_the_gyro_as_a_step():
    """After a reset the first D term is -kd * gyro / dt: 1250 counts per deg/s."""
    p = load_profile("cf21")
    ctrl = AttitudeController(p.controller, p.rates, p.realism.firmware)
    level = (0.0, 0.0, 0.0)
    ctrl.update(2, 0.0, level, level, (1.0, 0.0, 0.0))
    ctrl.update(4, 30000.0, level, level, (1.0, 0.0, 0.0))
    # kp (0 - 1) + kd (-(1 - 0) / dt) + ki (0 - 1) dt = -250 - 1250 - 1, in
    # float32 (dt = 0.002 is not exact: -1500.99998...), truncated toward 0
    assert ctrl.roll_out == -1500
    ideal = AttitudeController(p.controller, p.rates)
    ideal.update(2, 0.0, level, level, (1.0, 0.0, 0.0))
    ideal.update(4, 30000.0, level, level, (1.0, 0.0, 0.0))
    assert ideal.roll_out == -251  # the idealised reset: no D step


def test_yaw_target_is_a_float32_sum():
    p = load_profile("cf21")
    ctrl = AttitudeController(p.controller, p.rates, p.realism.firmware)
    level = (0.0, 0.0, 0.0)
    y = np.float32(0.0)
    for step in range(2, 20002, 2):
        ctrl.update(step, 30000.0, (0.0, 0.0, 33.3), level, level)
        y = np.float32(y + np.float32(np.float32(33.3) * np.float32(0.002)))
        while y > 180:
            y = np.float32(y - np.float32(360))
        assert ctrl.yaw_des == float(y)


# -- the 2014 angle loop's time step ----------------------------------------------


def roll_step(realism: Realism, seconds: float = 6.0) -> tuple[float, float]:
    """cf1-2014 10° roll step at hover: (10-90 % rise, overshoot)."""
    p = load_profile("cf1-2014")
    v = Vehicle(p, (0.0, 0.0, 1.0), realism=realism)
    u = int(round(hover_command(p)))
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
    v.step(500)
    roll = []
    for k in range(round(seconds * 1000)):
        if k % 10 == 0:
            v.set_setpoint(LegacySetpoint(10.0, 0.0, 0.0, u))
        v.step()
        roll.append(math.degrees(v.euler_world()[0]))
    y = np.array(roll)
    rise = (np.argmax(y >= 9.0) - np.argmax(y >= 1.0)) / 1000
    return rise, (y.max() - 10.0) / 10.0


def test_2014_angle_step_matches_the_2014_firmware():
    """Notes §14.3: the 2014 firmware's roll step rises in 488 ms, 6.0 % overshoot."""
    rise, over = roll_step(Realism(firmware=True))
    assert rise == pytest.approx(0.488, abs=0.01)
    assert over == pytest.approx(0.060, abs=0.005)
    rise0, over0 = roll_step(Realism())  # the idealised loop: 430 ms, 10.3 %
    assert rise0 == pytest.approx(0.430, abs=0.02)
    assert over0 == pytest.approx(0.103, abs=0.01)


def test_2014_effective_integral_is_half_the_nominal():
    """Ideal inner loop: (3.5 s + 1)/(s^2 + 3.5 s + 1) (ki 2 at half the dt)."""
    t = np.linspace(0.0, 8.0, 8001)
    _, y = signal.step(([3.5, 1.0], [1.0, 3.5, 1.0]), T=t)
    over = y.max() - 1.0
    rise_ideal = t[np.argmax(y >= 0.9)] - t[np.argmax(y >= 0.1)]
    rise, measured_over = roll_step(Realism(firmware=True))
    assert measured_over == pytest.approx(over, abs=0.02)
    assert rise < rise_ideal  # the real inner loop and motors lead the ideal one
