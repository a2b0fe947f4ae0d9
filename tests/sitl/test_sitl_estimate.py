"""The vehicle's own estimate, ``--no-mocap`` and the PX4 parameters, in process.

`sitl.physics.estimate` is the one estimate the emulator reports; here it
is checked on its own against a closed-form trajectory, then through a
real `Sitl` (socket on loopback, nobody listening; what it sends is
captured before the socket) for LOCAL_POSITION_NED and the absence of
motion capture, and the parameters PX4 names (MPC_THR_HOVER and the angle
P gains) against the profile's own thrust map.
"""

import numpy as np
import pytest

from protocol.codec import Received
from protocol.messages import (
    AttitudeQuaternion,
    LocalPositionNed,
    Odometry,
    ParamRequestRead,
    ParamValue,
)
from protocol.thrust import LEGACY_THRUST_FULL
from sitl.cli import build_parser, config_from_args
from sitl.firmware.thrust_map import thrust_function
from sitl.physics.estimate import EstimateConfig, StateEstimate
from sitl.physics.mocap import Mocap, MocapConfig
from sitl.profile import load_profile
from sitl.px4.server import VehicleServer
from sitl.runner import Sitl
from sitl.vehicle import Vehicle


def moving(estimate: StateEstimate, seconds: float = 1.0) -> None:
    """Observe p = (t, 2t, 3 - t), v = (1, 2, -1) every ms for ``seconds``."""
    for k in range(round(seconds * 1000) + 1):
        t = k / 1000
        estimate.observe(t, (t, 2 * t, 3 - t), (1.0, 2.0, -1.0))


def test_the_default_estimate_is_the_true_state_now():
    estimate = StateEstimate()
    moving(estimate)
    sample = estimate.at(1.0)
    assert sample.t_sample == 1.0
    assert sample.position_world == (1.0, 2.0, 2.0)
    assert sample.velocity_world == (1.0, 2.0, -1.0)


def test_latency_reports_the_state_that_long_ago_between_passes():
    """25 ms of latency: the state at t - 25 ms, interpolated, stamped with it."""
    estimate = StateEstimate(EstimateConfig(latency_s=0.025))
    for k in range(0, 1001, 20):  # a physics pass every 20 ms
        t = k / 1000
        estimate.observe(t, (t, 2 * t, 3 - t), (1.0, 2.0, -1.0))
    sample = estimate.at(1.0)
    assert sample.t_sample == pytest.approx(0.975)
    assert sample.position_world == pytest.approx((0.975, 1.95, 2.025), abs=1e-12)
    assert estimate.at(0.01).t_sample == 0.0  # never before boot


def test_noise_has_the_configured_spread_and_no_bias():
    estimate = StateEstimate(EstimateConfig(noise_m=0.002), seed=3)
    moving(estimate)
    err = np.array([estimate.at(1.0).position_world for _ in range(3000)]) - [1, 2, 2]
    assert np.std(err, axis=0) == pytest.approx([0.002] * 3, rel=0.1)
    assert np.abs(err.mean(axis=0)).max() < 2e-4


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="latency_s = 2.0: expected 0 <= latency"):
        EstimateConfig(latency_s=2.0)
    with pytest.raises(ValueError, match="noise_m = -1.0: expected"):
        EstimateConfig(noise_m=-1.0)


def test_disabled_mocap_never_samples():
    mocap = Mocap(MocapConfig(enabled=False))
    for k in range(1000):
        mocap.observe(k / 1000, (0.0, 0.0, 0.0))
    assert mocap.taken == 0 and mocap.poll(10.0) == []
    assert mocap.next_sample_t == float("inf")


def fly_sitl(*flags: str, seconds: float = 1.0) -> list:
    """What a real `Sitl` sends in ``seconds`` of vehicle time with ``flags``."""
    args = build_parser().parse_args(
        ["--link", "udpout:127.0.0.1:9", "--seed", "1", *flags]
    )
    sitl = Sitl(config_from_args(args))
    sent: list = []
    sitl._send = lambda out: sent.extend(o.message for o in out)
    try:
        sitl.advance(seconds)
    finally:
        sitl.close()
    return sent


def test_no_mocap_streams_only_the_vehicles_late_noisy_estimate():
    """--no-mocap: no ODOMETRY; LOCAL_POSITION_NED 20 ms old with 3 mm noise."""
    with_mocap = fly_sitl()
    assert sum(isinstance(m, Odometry) for m in with_mocap) >= 99
    truth = [m for m in with_mocap if isinstance(m, LocalPositionNed)]
    assert all(m.pos_ned == (0.0, 0.0, 0.0) for m in truth)  # on the ground, exact
    sent = fly_sitl("--no-mocap", "--estimate-noise", "0.003",
                    "--estimate-latency", "0.02")  # fmt: skip
    assert not any(isinstance(m, Odometry) for m in sent)
    positions = [m for m in sent if isinstance(m, LocalPositionNed)]
    assert len(positions) >= 49  # the 50 Hz stream
    lags, now_ms = [], None
    for m in sent:  # each position goes out with the attitude of its pass
        if isinstance(m, AttitudeQuaternion):
            now_ms = m.time_boot_ms
        elif isinstance(m, LocalPositionNed) and now_ms is not None:
            lags.append(now_ms - m.time_boot_ms)
    assert len(lags) >= 48  # stamped 20 ms in the past (ms truncated: +-1)
    assert all(19 <= lag <= 21 for lag in lags[1:]), lags
    spread = np.std([m.pos_ned for m in positions], axis=0)
    assert spread == pytest.approx([0.003] * 3, rel=0.35)


@pytest.mark.parametrize("name", ["cf1-2014", "cf21"])
def test_px4_parameters_are_served_from_the_profile(name):
    """MPC_THR_HOVER is the normalized thrust whose four motors hold m g."""
    profile = load_profile(name)
    server = VehicleServer(Vehicle(profile, (0.0, 0.0, 0.0)))
    values = {}
    for param in ("MPC_THR_HOVER", "MC_ROLL_P", "MC_PITCH_P"):
        read = ParamRequestRead(target_system=1, target_component=1, param_id=param)
        (out,) = server.handle(Received(read, 245, 191, 0, False, 2, b""), 0.0)
        assert isinstance(out.message, ParamValue) and out.message.param_id == param
        values[param] = out.message.param_value
    hover = values["MPC_THR_HOVER"]
    assert 0.3 < hover < 0.9
    motor = thrust_function(profile.thrust_map)(hover * LEGACY_THRUST_FULL)
    assert 4 * motor == pytest.approx(profile.weight_n, rel=1e-9)
    expected = {"cf1-2014": 0.748, "cf21": 0.637}[name]  # docs/sitl.md
    assert hover == pytest.approx(expected, abs=5e-4)
    assert values["MC_ROLL_P"] == profile.controller.roll_angle.kp
    assert values["MC_PITCH_P"] == profile.controller.pitch_angle.kp
