"""Tracking gains derived from the vehicle's lags: the margin they claim, checked."""

import cmath
import math

import numpy as np
import pytest

from offboard.guidance.gain_design import (
    DELAY_S,
    INTEGRAL_RATIO,
    LAB_LATENCY_S,
    LAB_ROUND_TRIP_S,
    PHASE_MARGIN_DEG,
    design_axis,
    loop_delay_s,
    loop_response,
    vehicle_gains,
)
from offboard.guidance.tracking import LEAD_RATIO
from offboard.vehicle.file import load_vehicle, vehicle_names

LAGS = [0.0, 0.0075, 0.0216, 0.045, 0.081, 0.25, 0.6]


def margin_at(design, lag_s: float, delay_s: float) -> tuple[float, float]:
    """|L| and the phase margin at the design's crossover, from L itself."""
    L = complex(loop_response(design.kp, design.kd, design.ki, lag_s, delay_s,
                              np.array([design.crossover]))[0])  # fmt: skip
    return abs(L), math.degrees(cmath.phase(-L))  # -L at angle PM when |L| = 1


@pytest.mark.parametrize("lag_s", LAGS)
@pytest.mark.parametrize("delay_s", [0.01, 0.03, 0.08])
def test_each_design_keeps_its_margin_and_is_the_fastest(lag_s, delay_s):
    d = design_axis(lag_s, delay_s)
    magnitude, margin = margin_at(d, lag_s, delay_s)
    assert magnitude == pytest.approx(1.0, abs=0.01)
    assert margin == pytest.approx(PHASE_MARGIN_DEG, abs=0.5)
    assert (d.kp, d.kd, d.ki) == pytest.approx(
        (d.omega**2, 2 * d.omega, INTEGRAL_RATIO * d.omega**3)
    )
    w = 1.05 * d.omega  # the next member of the family loses the margin
    L = loop_response(w * w, 2 * w, INTEGRAL_RATIO * w**3, lag_s, delay_s,
                      np.logspace(-2, 3, 20000))  # fmt: skip
    k = int(np.flatnonzero(np.abs(L) >= 1)[-1])
    assert math.degrees(cmath.phase(-L[k])) < PHASE_MARGIN_DEG


def closed_loop_step(kp, kd, ki, lag_s, delay_s, seconds=12.0, dt=1e-4):
    """Position after a unit reference step: the linear loop simulated in time."""
    n_delay = round(delay_s / dt)
    queue = [0.0] * max(n_delay, 1)
    p = v = a = integral = 0.0
    out = []
    for _ in range(int(seconds / dt)):
        e = 1.0 - p
        integral += e * dt
        queue.append(kp * e - kd * v + ki * integral)
        command = queue.pop(0)
        a += (command - a) * dt / lag_s if lag_s > 0 else command - a
        v += a * dt
        p += v * dt
        out.append(p)
    return np.array(out)


@pytest.mark.parametrize("lag_s", [0.0216, 0.081, 0.25])
def test_the_designed_loop_settles_with_a_bounded_overshoot(lag_s):
    """Independent of the frequency response: stable, a bounded overshoot."""
    d = design_axis(lag_s, 0.03)
    p = closed_loop_step(d.kp, d.kd, d.ki, lag_s, 0.03, seconds=60 / d.omega)
    assert 1.0 < p.max() < 1.4  # 14 % at 30 deg (the zero and the integral)
    assert abs(p[-1] - 1.0) < 0.02  # the integral removes the rest


def test_slower_vehicles_get_softer_gains():
    gains = [design_axis(lag, 0.03).kp for lag in LAGS]
    assert gains == sorted(gains, reverse=True)


@pytest.mark.parametrize("name", vehicle_names())
def test_every_vehicle_file_gets_gains_from_its_own_lags(name):
    v = load_vehicle(name)
    g = vehicle_gains(v)
    h = design_axis(LEAD_RATIO * v.attitude_lag_s)
    z = design_axis(LEAD_RATIO * v.thrust_lag_s)
    assert g.kp.tolist() == pytest.approx([h.kp, h.kp, z.kp])
    assert g.kd.tolist() == pytest.approx([h.kd, h.kd, z.kd])
    assert g.integral_axes == "all" and g.ki_active.tolist() == pytest.approx(
        [h.ki, h.ki, z.ki]
    )


def test_a_lag_and_delay_of_zero_is_refused():
    with pytest.raises(ValueError, match="lag_s = 0.0, delay_s = 0.0"):
        design_axis(0.0, 0.0)
    with pytest.raises(ValueError, match="expected >= 0"):
        design_axis(-0.1)


def test_a_laggy_or_slow_source_lengthens_the_delay_and_softens_the_gains():
    assert loop_delay_s(0.01, 0.01) == DELAY_S  # a lab: what DELAY_S covers
    assert loop_delay_s(0.035, 0.01) == pytest.approx(DELAY_S + 0.03)  # both ways
    assert loop_delay_s(0.01, 0.02) == pytest.approx(DELAY_S + 0.005)  # 50 Hz
    lab, laggy = (
        design_axis(0.081, DELAY_S),
        design_axis(0.081, loop_delay_s(0.035, 0.01)),
    )
    assert laggy.kp < 0.7 * lab.kp
    assert margin_at(laggy, 0.081, loop_delay_s(0.035, 0.01))[1] == pytest.approx(
        PHASE_MARGIN_DEG, abs=0.5
    )


def test_a_measured_round_trip_counts_once_beside_the_fixes_latency():
    """A round trip adds as measured, beside the fixes' latency (not doubled).

    The guidance clock hides the way down from a fix's latency; the round
    trip holds both ways.
    """
    lab = LAB_LATENCY_S + LAB_ROUND_TRIP_S
    assert loop_delay_s(0.01, 0.01, 0.004) == DELAY_S  # within the lab's
    assert loop_delay_s(0.005, 0.01, 0.045) == pytest.approx(
        DELAY_S + 0.05 - lab
    )  # a 20 ms link each way, 5 ms jitter (the lossy-link flight's figures)
    assert loop_delay_s(0.035, 0.01, 0.005) == pytest.approx(
        DELAY_S + 0.04 - lab
    )  # a late source on a quick link: its latency once, not twice
