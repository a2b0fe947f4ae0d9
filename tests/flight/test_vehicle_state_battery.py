"""The battery's voltage from SYS_STATUS: believed if a cell's, counted if not."""

import math

import pytest

from offboard.flight.link.vehicle_state import MAX_BATTERY_V, VehicleState
from protocol.codec import Codec
from protocol.enums import MavComponent
from protocol.messages import Attitude, SysStatus

VEHICLE = Codec(1, MavComponent.AUTOPILOT)
RUNNER = Codec(245, 191)


def hear(state: VehicleState, volts: float) -> None:
    for rx in RUNNER.decode(VEHICLE.encode(SysStatus(voltage_battery_v=volts))):
        state.accept(rx, 0.0)


def test_the_voltage_is_taken_in_volts():
    state = VehicleState(system_id=1)
    assert state.battery_v is None and state.battery_t is None
    hear(state, 3.712)
    assert state.battery_v == pytest.approx(3.712, abs=1e-3)  # wire: mV
    assert state.battery_t is None  # no vehicle time heard yet: when is unknown


def test_the_voltage_is_stamped_with_the_vehicle_time_it_was_heard_at():
    """SYS_STATUS has no stamp: the runner needs to know it was heard in the air."""
    state = VehicleState(system_id=1)
    for rx in RUNNER.decode(
        VEHICLE.encode(Attitude(time_boot_ms=12_500, roll=0.0, pitch=0.0, yaw=0.0))
    ):
        state.accept(rx, 0.0)
    hear(state, 3.8)
    assert state.battery_t == pytest.approx(12.5, abs=0.05)


def test_an_unknown_voltage_changes_nothing():
    """NaN is how a vehicle says it does not know (wire: UINT16_MAX)."""
    state = VehicleState(system_id=1)
    hear(state, 3.9)
    hear(state, math.nan)
    assert state.battery_v == pytest.approx(3.9, abs=1e-3)
    assert not state.rejections.counts


@pytest.mark.parametrize("volts", [0.0, MAX_BATTERY_V + 1.0])
def test_a_voltage_no_battery_has_is_refused_and_counted(volts):
    state = VehicleState(system_id=1)
    hear(state, 3.9)
    hear(state, volts)
    assert state.battery_v == pytest.approx(3.9, abs=1e-3)
    assert state.rejections.counts["out_of_range:SYS_STATUS"] == 1
