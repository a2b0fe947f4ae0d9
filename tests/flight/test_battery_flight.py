"""A cf1-2014 hover on a draining cell, through the real runner and SITL."""

import pytest
from bench_battery_hover import capacity_for, fly_draining_hover
from fly_harness import SPEED

from offboard.flight.outcome import Outcome
from protocol.frames import GRAVITY_M_S2

pytestmark = pytest.mark.timeout(120)


@pytest.mark.flight
def test_a_draining_cell_is_fed_forward_and_the_hover_holds():
    """From full, a 20 s hover drains the cell by 0.3 V: it holds within 1.5 cm.

    The 2014 firmware does not compensate its battery, so the vehicle ends
    some 20 % weaker per command. Guidance scales the command by the
    reported voltage: the battery factor rises with the drain and the z
    integral does not follow it (without the factor it climbs by about
    0.2 g and runs into its reach; the hover then sagged by 6 cm).
    """
    # the cell is sized so that the landing too has charge left: 3.6 V at 28 s
    summary, hover, volts = fly_draining_hover(20.0, capacity_for(28.0, 3.6), SPEED)
    assert summary.outcome is Outcome.COMPLETED, summary.reason
    assert max(volts) - min(volts) > 0.4  # V: the cell did drain, at rest to load
    assert hover["factor"] - hover["factor_start"] > 0.1  # 1.03 -> 1.16 here
    moved = hover["integral"] - hover["integral_start"]
    assert abs(moved) < 0.08 * GRAVITY_M_S2, hover
    assert summary.tracking_max_m < 0.015
