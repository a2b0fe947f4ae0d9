"""The model of a PX4 vehicle from its parameters."""

import math

import pytest

from offboard.vehicle.px4 import PX4_PARAMS, Px4ParamError, px4_vehicle
from offboard.vehicle.thrust_model import LinearThrust

PARAMS = {"MPC_THR_HOVER": 0.42, "MC_ROLL_P": 6.5, "MC_PITCH_P": 5.0}


def test_linear_thrust_with_the_missions_mass_and_the_slower_axis_lag():
    v = px4_vehicle(PARAMS, 0.019, 0.028, 0.279)
    assert v.name == "px4" and PX4_PARAMS == (
        "MPC_THR_HOVER",
        "MC_ROLL_P",
        "MC_PITCH_P",
    )
    assert v.thrust == LinearThrust(0.42, 0.019)
    assert (v.mass_kg, v.thrust_min_n, v.thrust_max_n) == (0.019, 0.028, 0.279)
    assert v.attitude_lag_s == pytest.approx(1 / 5.0)  # 1/P of the slower loop
    assert "MPC_THR_HOVER = 0.42" in v.description


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("MPC_THR_HOVER", 1.2, "MPC_THR_HOVER = 1.2: expected 0 < hover < 1"),
        ("MPC_THR_HOVER", math.nan, "MPC_THR_HOVER = nan: expected a normalized"),
        ("MC_PITCH_P", 0.0, "MC_PITCH_P = 0.0: expected a gain > 0 1/s"),
        ("MC_ROLL_P", None, "MC_ROLL_P = None: expected a gain > 0 1/s"),
    ],
)
def test_unusable_values_name_the_parameter(name, value, message):
    params = PARAMS | {name: value}
    if value is None:
        del params[name]
    with pytest.raises(Px4ParamError, match=message.replace("(", r"\(")):
        px4_vehicle(params, 0.019, 0.028, 0.279)
