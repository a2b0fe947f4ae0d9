"""Reading the vehicle's parameters (``--vehicle px4``): asked again until answered.

A vehicle in this process (a `UdpLink` on loopback, pumped through the
session's receivers, its clock 4x real time) that answers
PARAM_REQUEST_READ as PX4 does, with one PARAM_VALUE, or not at all.
"""

from __future__ import annotations

import time

import pytest

from offboard.flight.config import FlyConfig
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.runner import Runner
from offboard.vehicle.thrust_model import LinearThrust
from protocol.codec import Codec
from protocol.enums import MavAutopilot, MavComponent, MavParamType, MavType
from protocol.link import UdpLink
from protocol.messages import Attitude, Heartbeat, ParamRequestRead, ParamValue
from protocol.modes import BaseMode, MavState

SPEED = 4.0
PX4 = {"MPC_THR_HOVER": 0.42, "MC_ROLL_P": 6.5, "MC_PITCH_P": 5.0}


class ParamVehicle:
    """Vehicle 1: heartbeat and attitude; answers parameter reads from ``params``.

    Attributes:
        ignore_first: requests per parameter dropped before answering (a lossy link).
        requests: the PARAM_REQUEST_READ received, by name.
    """

    def __init__(self, runner_port: int, params: dict[str, float], ignore_first=0):
        self.link = UdpLink(f"udpout:127.0.0.1:{runner_port}",
                            Codec(1, MavComponent.AUTOPILOT))  # fmt: skip
        self.params = params
        self.ignore_first = ignore_first
        self.requests: dict[str, int] = {}
        self._t0 = time.monotonic() - 1.0
        self._next = 0.0

    def pump(self) -> None:
        """Answer what asks, send a heartbeat and an attitude every 10 ms."""
        for rx in self.link.recv(0.0):
            msg = rx.message
            if isinstance(msg, ParamRequestRead) and msg.target_system == 1:
                n = self.requests[msg.param_id] = self.requests.get(msg.param_id, 0) + 1
                if msg.param_id in self.params and n > self.ignore_first:
                    self.link.send(ParamValue(
                        param_id=msg.param_id, param_value=self.params[msg.param_id],
                        param_type=MavParamType.REAL32, param_count=len(self.params),
                        param_index=list(self.params).index(msg.param_id)))  # fmt: skip
        t = (time.monotonic() - self._t0) * SPEED
        if t >= self._next:
            self._next = t + 0.01
            beat = Heartbeat(type=MavType.QUADROTOR, autopilot=MavAutopilot.PX4,
                             base_mode=BaseMode.CUSTOM_MODE_ENABLED, custom_mode=0,
                             system_status=MavState.STANDBY)  # fmt: skip
            self.link.send(beat)
            self.link.send(Attitude(time_boot_ms=int(t * 1e3), roll=0, pitch=0, yaw=0))


def read(
    params: dict[str, float], ignore_first: int = 0
) -> tuple[Runner, ParamVehicle]:
    """A ``--vehicle px4`` runner connected to a `ParamVehicle`, its model read."""
    config = FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0", sysid=1,
                       vehicle="px4", param_timeout_s=2.0)  # fmt: skip
    runner = Runner(config)
    fake = ParamVehicle(runner.link.local_address[1], params, ignore_first)
    runner.session.receivers.append(fake.pump)
    try:
        runner.phases.connect()
        runner._read_vehicle()
    finally:
        runner.vehicle.close()
        fake.link.close()
    return runner, fake


def test_the_px4_model_is_read_from_the_vehicle():
    runner, fake = read(PX4)
    model = runner.vehicle_model
    assert model is not None and model.name == "px4"
    assert isinstance(model.thrust, LinearThrust) and model.thrust.mass_kg == 0.019
    assert model.thrust.hover_fraction == pytest.approx(0.42)  # float32 on the wire
    lead_s = runner.flown.feed_forward.lead_s
    assert lead_s == pytest.approx(1 / 5.0)  # the slower angle loop
    assert runner.guidance.thrust_model == model.thrust
    assert fake.requests == dict.fromkeys(PX4, 1)


def test_a_read_lost_is_asked_again():
    runner, fake = read(PX4, ignore_first=2)
    assert runner.vehicle_model is not None
    assert fake.requests == dict.fromkeys(PX4, 3)  # every 0.5 vehicle s


def test_no_answer_is_a_named_outcome_naming_what_is_missing():
    with pytest.raises(FlightEnded) as ended:
        read({"MC_ROLL_P": 6.5, "MC_PITCH_P": 5.0})
    assert ended.value.outcome is Outcome.VEHICLE_PARAMS_FAILED
    assert Outcome.VEHICLE_PARAMS_FAILED.exit_code == 1
    reason = ended.value.reason
    assert reason.startswith("no PARAM_VALUE for MPC_THR_HOVER within 2 s")
    assert "PARAM_REQUEST_READ sent MPC_THR_HOVER 4x" in reason  # 0, 0.5, 1, 1.5 s


def test_an_unusable_answer_is_the_same_outcome():
    with pytest.raises(FlightEnded) as ended:
        read(PX4 | {"MPC_THR_HOVER": 1.5})
    assert ended.value.outcome is Outcome.VEHICLE_PARAMS_FAILED
    assert ended.value.reason == "MPC_THR_HOVER = 1.5: expected 0 < hover < 1"
