"""offboard fly against the SITL over real UDP, in accelerated mode."""

import math
import time

import pytest
from fly_harness import SPEED, sitl_and_runner

from offboard.flight.config import FlyConfig
from offboard.flight.position_source import PositionSource
from offboard.flight.runner import Runner
from offboard.recording.reader import read_recording
from protocol.codec import Codec
from protocol.enums import MavCmd
from protocol.link import UdpLink
from protocol.messages import CommandLong
from protocol.modes import BaseMode, Px4AutoSubMode, Px4MainMode

pytestmark = pytest.mark.timeout(120)


@pytest.mark.flight
@pytest.mark.parametrize("mission", ["table_4_2", "table_4_3"])
def test_thesis_missions_fly_from_the_ground_and_back(mission):
    """Take-off, mission, hold, landing, disarm; lands within 5 cm of the goal."""
    with sitl_and_runner(mission) as flight:
        summary = flight.runner.run().to_json()
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["position_source"] == "mocap"  # --position auto, mocap streams
    assert summary["segments"] == ["takeoff", "mission", "hold", "land", "touchdown"]
    assert summary["final_error_m"] < 0.05
    assert summary["tracking_rms_m"] < 0.03  # the bench: 1.5-1.9 cm with impairments
    worst = summary["segment_max_m"]  # the take-off starts at lift-off, no overshoot
    assert worst["takeoff"] < 0.05 and worst["land"] < 0.05, worst
    assert summary["tracking_max_m"] < 0.06
    assert abs(summary["fuel_used"] / summary["fuel_planned"] - 1) < 0.1
    # 100 Hz, within 15 %: a 3 ms stall of a loaded 2-core machine costs a tick
    assert summary["loop"]["rate_hz"] == pytest.approx(100, rel=0.15)
    assert math.isfinite(summary["flight_time_s"])


@pytest.mark.flight
def test_a_px4_style_vehicle_flies_on_its_own_estimate(tmp_path):
    """No mocap (``sitl --no-mocap``): Table 4.2 on LOCAL_POSITION_NED alone.

    The estimate is 20 ms late with 2 mm of noise at 50 Hz (the runner
    measures all three and fuses at the stamps): a poorer source than the
    lab's mocap (1 mm, 100 Hz), so 4 cm RMS where the mocap flights have 3
    (1.7 cm on a quiet machine, 3.0-3.3 on a loaded one).
    The recording's metadata names the source.
    """
    with sitl_and_runner("table_4_2", "--no-mocap", "--estimate-noise", "0.002",
                         "--estimate-latency", "0.02", record=tmp_path / "f.rrd",
                         position=PositionSource.VEHICLE) as flight:  # fmt: skip
        summary = flight.runner.run().to_json()
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["position_source"] == "vehicle"
    metadata = read_recording(tmp_path / "f.rrd").metadata
    assert metadata["position_source"] == "vehicle"
    stream = metadata["position_stream"]
    assert stream["stream"] == "LOCAL_POSITION_NED"
    assert stream["rate_hz"] == pytest.approx(50, rel=0.1)
    assert stream["latency_s"] == pytest.approx(0.02, abs=0.015)
    assert stream["measurement_std_m"] == pytest.approx(0.002, rel=0.4)
    assert metadata["vehicle"]["name"] == "cf1-2014"
    assert metadata["vehicle"]["ff_lead_s"] == 0.27
    assert any("position source: vehicle (LOCAL_POSITION_NED" in x for x in flight.log)
    assert summary["final_error_m"] < 0.05
    assert summary["tracking_rms_m"] < 0.04
    assert summary["tracking_max_m"] < 0.06
    assert abs(summary["fuel_used"] / summary["fuel_planned"] - 1) < 0.1


@pytest.mark.flight
def test_a_px4_vehicle_flies_on_its_hover_thrust_parameter():
    """--vehicle px4: MPC_THR_HOVER read from the emulator, the linear model flown.

    The cf1-2014 table is not linear (about 35 % more force per thrust at
    hover than the line through its hover point), so it tracks less well
    than on the fitted map; the adaptive thrust holds the hover.
    """
    with sitl_and_runner("table_4_2", vehicle="px4") as flight:
        summary = flight.runner.run().to_json()
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["profile"] == "px4"
    model = flight.runner.vehicle_model
    assert model is not None and model.thrust.hover_fraction == pytest.approx(
        0.748, abs=5e-4
    )  # the SITL's hover command over 60000, as served
    said = (
        f"vehicle px4: a PX4 vehicle: MPC_THR_HOVER = {model.thrust.hover_fraction:.4g}"
    )
    assert any(said in line for line in flight.log)
    assert summary["final_error_m"] < 0.05
    assert summary["tracking_rms_m"] < 0.05
    assert summary["tracking_max_m"] < 0.1
    assert abs(summary["fuel_used"] / summary["fuel_planned"] - 1) < 0.1


@pytest.mark.flight
def test_telemetry_loss_ends_the_flight():
    """The vehicle goes silent mid-flight: TELEMETRY_LOST within 0.5 s."""
    with sitl_and_runner("table_4_2") as flight:
        thread, out = flight.run_in_thread()
        while not any(" s mission " in line for line in flight.log):
            time.sleep(0.01)
            assert thread.is_alive()
        flight.sitl.kill()
        killed = time.monotonic()
        thread.join(timeout=10)
        assert time.monotonic() - killed < 1.0  # wall time, whatever the speed
    assert out["outcome"] == "telemetry_lost"
    silence = float(out["reason"].split("for ")[1].split(" s")[0])
    assert 0.5 <= silence < 0.5 + 0.1 * SPEED  # vehicle s: the limit, one tick late


@pytest.mark.flight
def test_offboard_loss_ends_the_flight():
    """Someone switches the vehicle to HOLD mid-flight: OFFBOARD_LOST."""
    with sitl_and_runner("table_4_2", sitl_listens=True) as flight:
        thread, out = flight.run_in_thread()
        while not any(" s mission " in line for line in flight.log):
            time.sleep(0.01)
            assert thread.is_alive()
        port = int(flight.runner.config.connect.rsplit(":", 1)[1])
        with UdpLink(f"udpout:127.0.0.1:{port}", Codec(200, 190)) as pilot:
            hold = CommandLong(target_system=1, target_component=1,
                               command=MavCmd.DO_SET_MODE,
                               param1=BaseMode.CUSTOM_MODE_ENABLED,
                               param2=Px4MainMode.AUTO,
                               param3=Px4AutoSubMode.LOITER)  # fmt: skip
            pilot.send(hold)
        thread.join(timeout=10)
    assert out["outcome"] == "offboard_lost"
    assert "AUTO.LOITER" in out["reason"]


@pytest.mark.flight
def test_ctrl_c_in_flight_lands_before_exiting():
    """Stop requested mid-mission: a landing is planned and flown, then disarm."""
    with sitl_and_runner("table_4_2") as flight:
        thread, out = flight.run_in_thread()
        while not any(" s mission " in line for line in flight.log):
            time.sleep(0.01)
            assert thread.is_alive()
        flight.runner.stop.set()
        thread.join(timeout=30)
    assert out["outcome"] == "interrupted"
    assert "landed and disarmed" in out["reason"]
    assert any("interrupted: landing" in line for line in flight.log)
    assert math.isfinite(out["flight_time_s"])


def test_no_vehicle_is_a_named_outcome():
    """Nobody answers: NO_VEHICLE after the connect deadline."""
    runner = Runner(FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0",
                              connect_timeout_s=0.5))  # fmt: skip
    summary = runner.run().to_json()
    assert summary["outcome"] == "no_vehicle"
