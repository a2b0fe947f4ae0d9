"""The horizontal feed-forward inverts the attitude loop's lag and delay."""

import numpy as np
import pytest

from offboard import plan
from offboard.flight_plan import FeedForward, build_flight
from offboard.mission.file import load_mission

GROUND = np.array([-1.0, -1.0, 0.0])
TAU, DELAY = 0.27, 0.06  # cf1-2014's attitude lag; the lab's loop + its excess


@pytest.fixture(scope="module")
def flight():
    mission = load_mission("table_4_2")
    return build_flight(mission, plan(mission), GROUND)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def test_the_direction_is_d_plus_tau_dd_dt_ahead_and_the_size_led_by_the_motors(
    flight,
):
    seg = flight.segment("mission")
    dt = seg.plan.dt
    for t in seg.start_t + np.linspace(0.3, seg.duration - 0.3, 17):
        ref = flight.reference(t, FeedForward(TAU, 0.025, DELAY))
        at = lambda s: flight.reference(s).u  # noqa: E731
        turn = (unit(at(t + DELAY + dt / 2)) - unit(at(t + DELAY - dt / 2))) / dt
        want = unit(at(t + DELAY)) + TAU * turn
        np.testing.assert_allclose(unit(ref.u), unit(want), atol=1e-12)
        assert np.linalg.norm(ref.u) == pytest.approx(np.linalg.norm(at(t + 0.025)))
        np.testing.assert_allclose(ref.position, flight.reference(t).position)


def delivered_error(flight, command) -> float:
    """RMS angle between the delivered thrust direction and the plan's, rad.

    Over the mission. The delivered direction follows the commanded one
    through ``DELAY`` and then a
    first-order lag ``TAU`` (1 ms steps). The plan's ``u`` is held over each
    node interval: it is compared averaged over one (no smooth response
    follows a step).
    """
    seg = flight.segment("mission")
    step, dt = 1e-3, seg.plan.dt
    times = np.arange(seg.start_t - 1.0, seg.end_t, step)
    sent = np.array([unit(command(t)) for t in times])
    lag = round(DELAY / step)
    x, errors = sent[0].copy(), []
    for k, t in enumerate(times):
        x += step / TAU * (sent[max(k - lag, 0)] - x)
        if t >= seg.start_t:
            around = np.linspace(t - dt / 2, t + dt / 2, 9)
            want = unit(np.mean([flight.reference(s).u for s in around], axis=0))
            errors.append(np.arccos(np.clip(unit(x) @ want, -1.0, 1.0)))
    return float(np.sqrt(np.mean(np.square(errors))))


def test_the_inverse_delivers_the_plans_direction_better_than_a_time_lead(flight):
    """Against the loop it inverts: a fifth of a pure time lead's error or less.

    Here 0.002 rad against 0.022 (the time lead of the lag and the delay)
    and 0.037 (no lead); inverting ``u`` itself, not its direction, gave
    0.079: a fuel-optimal plan's thrust size jumps between its bounds.
    """
    inverse = delivered_error(
        flight, lambda t: flight.reference(t, FeedForward(TAU, 0.0, DELAY)).u
    )
    time_lead = delivered_error(flight, lambda t: flight.reference(t + TAU + DELAY).u)
    unled = delivered_error(flight, lambda t: flight.reference(t).u)
    assert inverse < time_lead / 5 and time_lead < unled, (inverse, time_lead, unled)
