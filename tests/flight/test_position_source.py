"""Where the position comes from: the choice of stream, and the estimator tuned to it.

The rules of `PositionFixes` on hand-made fixes; the vehicle state turning
LOCAL_POSITION_NED and ODOMETRY into fixes of their streams; and the
runner's preflight choosing and measuring a source against a vehicle in
this process (a `UdpLink` on loopback, pumped through the session's
receivers, its clock running 4x) that streams motion capture or only its
own estimate, at its own rate and latency (`offboard.flight.source_choice`).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from offboard.flight.config import FlyConfig
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_state import VehicleState
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.position_source import (
    LOCAL_POSITION_STREAM,
    MIN_FIXES,
    MOCAP_STREAM,
    PositionFix,
    PositionFixes,
    PositionSource,
)
from offboard.flight.runner import Runner
from offboard.flight.source_choice import SourceChoice, choose_source
from offboard.guidance.estimation import ObserverParams
from protocol.codec import Codec
from protocol.enums import EstimatorType, MavAutopilot, MavComponent, MavType
from protocol.frames import ned_from_world
from protocol.link import UdpLink
from protocol.messages import (
    Attitude,
    Heartbeat,
    LocalPositionNed,
    Odometry,
)
from protocol.modes import BaseMode, MavState, Px4AutoSubMode, Px4MainMode
from protocol.modes import px4_custom_mode as custom_mode

VIO = "ODOMETRY/VIO"


def fix(stream: str, t: float) -> PositionFix:
    return PositionFix(t, np.array([0.0, 0.0, 1.0]), stream, t)


def offer(fixes: PositionFixes, stream: str, n: int, rate_hz: float, t0=0.0) -> None:
    for k in range(n):
        fixes.offer(fix(stream, t0 + k / rate_hz))


def test_auto_takes_mocap_when_it_streams_even_if_slower():
    fixes = PositionFixes(PositionSource.AUTO, window_s=0.5)
    assert fixes.decide(0.0) is None
    offer(fixes, LOCAL_POSITION_STREAM, 2 * MIN_FIXES, 50.0)  # the estimate first
    offer(fixes, MOCAP_STREAM, MIN_FIXES - 1, 20.0)
    assert fixes.decide(1.5) is None  # mocap heard: wait for its fixes
    fixes.offer(fix(MOCAP_STREAM, 2.0))
    assert fixes.decide(2.0) == MOCAP_STREAM
    fixes.offer(fix(LOCAL_POSITION_STREAM, 3.0))
    fixes.offer(fix(MOCAP_STREAM, 3.0))
    assert [f.stream for f in fixes.take()] == [MOCAP_STREAM]  # only the chosen


def test_auto_takes_the_vehicles_estimate_after_the_window_without_mocap():
    fixes = PositionFixes(PositionSource.AUTO, window_s=0.5)
    fixes.decide(10.0)  # the window starts at the first question
    offer(fixes, LOCAL_POSITION_STREAM, MIN_FIXES + 5, 50.0, t0=10.0)
    offer(fixes, VIO, MIN_FIXES, 30.0, t0=10.0)
    assert fixes.decide(10.4) is None  # mocap may still come
    assert fixes.decide(10.5) == LOCAL_POSITION_STREAM  # the faster of the two
    assert fixes.take() == []  # new fixes from now on
    fixes.replay()
    assert len(fixes.take()) == MIN_FIXES + 5  # or those kept, for a new observer


def test_fixed_choices_ignore_the_other_kind():
    mocap = PositionFixes(PositionSource.MOCAP)
    offer(mocap, LOCAL_POSITION_STREAM, 50, 50.0)
    assert mocap.decide(5.0) is None and mocap.take() == []
    offer(mocap, MOCAP_STREAM, MIN_FIXES, 100.0)
    assert mocap.decide(5.0) == MOCAP_STREAM
    vehicle = PositionFixes(PositionSource.VEHICLE)
    offer(vehicle, MOCAP_STREAM, 50, 100.0)
    assert vehicle.decide(0.0) is None
    offer(vehicle, VIO, MIN_FIXES, 30.0)
    assert vehicle.decide(0.0) == VIO  # no window: the first estimate ready


def test_a_fix_not_newer_than_its_streams_last_is_refused():
    fixes = PositionFixes(PositionSource.VEHICLE)
    assert fixes.offer(fix(VIO, 1.0)) and not fixes.offer(fix(VIO, 1.0))
    assert not fixes.offer(fix(VIO, 0.9)) and fixes.offer(fix(MOCAP_STREAM, 0.9))
    assert fixes.counts() == {MOCAP_STREAM: 1, VIO: 1}


# ---- the vehicle state ---------------------------------------------------------

AUTOPILOT = Codec(1, MavComponent.AUTOPILOT)
MOCAP = Codec(1, MavComponent.VISUAL_INERTIAL_ODOMETRY)
RUNNER = Codec(245, MavComponent.ONBOARD_COMPUTER)


def test_vehicle_state_makes_fixes_of_every_stream_in_world_frame():
    state = VehicleState(1, Rejections(), PositionFixes(PositionSource.VEHICLE))
    frames = []
    for k in range(MIN_FIXES):  # the estimate 30 ms behind the attitude sent with it
        ms = 10_000 + 20 * k
        frames.append(
            AUTOPILOT.encode(Attitude(time_boot_ms=ms, roll=0, pitch=0, yaw=0))
        )
        frames.append(
            AUTOPILOT.encode(
                LocalPositionNed(
                    time_boot_ms=ms - 30, pos_ned=(1.0, 2.0, -1.5), vel_ned=(0.0,) * 3
                )
            )
        )
        frames.append(
            MOCAP.encode(
                Odometry(
                    time_usec=ms * 1000,
                    pos_ned=(9.0, 9.0, -9.0),
                    q_ned_frd=(float("nan"),) * 4,
                    estimator_type=EstimatorType.MOCAP,
                )
            )
        )
    for frame in frames:
        for rx in RUNNER.decode(frame):
            state.accept(rx, time.monotonic())
    assert state.positions.decide(10.0) == LOCAL_POSITION_STREAM
    state.positions.replay()
    taken = state.take_fixes()
    assert len(taken) == MIN_FIXES
    assert np.allclose(taken[0].position_world, [2.0, 1.0, 1.5])  # NED -> world
    latencies = [f.received_t - f.t for f in taken]
    assert latencies == pytest.approx([0.03] * MIN_FIXES, abs=0.005)
    assert state.positions.count(MOCAP_STREAM) == MIN_FIXES


# ---- the runner's preflight against a vehicle in this process ----------------

SPEED = 4.0
"""The loopback vehicle's clock: vehicle s per wall s."""


class StreamingVehicle:
    """Vehicle 1 on the ground: heartbeat, attitude, its estimate, maybe mocap.

    Args:
        runner_port: where the runner listens.
        mocap_hz: motion-capture ODOMETRY rate (0: none).
        estimate_hz: LOCAL_POSITION_NED rate.
        estimate_latency_s: how old the state each LOCAL_POSITION_NED
            describes is (its stamp that much behind the attitude's).
        estimate_noise_m: position noise per axis of the estimate.
    """

    def __init__(
        self,
        runner_port: int,
        mocap_hz: float,
        estimate_hz: float = 50.0,
        estimate_latency_s: float = 0.0,
        estimate_noise_m: float = 0.0,
    ):
        self.link = UdpLink(f"udpout:127.0.0.1:{runner_port}", AUTOPILOT)
        self.periods = {"attitude": 0.01, "estimate": 1 / estimate_hz}
        if mocap_hz:
            self.periods["mocap"] = 1 / mocap_hz
        self.latency = estimate_latency_s
        self.noise = estimate_noise_m
        self.position_world = np.array([-1.0, -1.0, 0.0])
        self._rng = np.random.default_rng(2)
        self._t0 = time.monotonic() - 5.0 / SPEED  # booted 5 vehicle s ago
        self._next = dict.fromkeys([*self.periods, "heartbeat"], self.t())

    def t(self) -> float:
        """Its clock, vehicle s since boot."""
        return (time.monotonic() - self._t0) * SPEED

    def pump(self) -> None:
        """Send what is due (the runner's traffic is read and dropped)."""
        self.link.recv(0.0)
        t = self.t()
        for name in list(self._next):
            due = self._next[name]
            if t >= due:  # stamped on schedule, however late the pump is called
                period = self.periods.get(name, 1.0)
                self._next[name] = max(due + period, t - period)
                self._send(name, due)

    def _send(self, name: str, t: float) -> None:
        ms = int(t * 1e3)
        if name == "heartbeat":
            self.link.send(
                Heartbeat(
                    type=MavType.QUADROTOR,
                    autopilot=MavAutopilot.PX4,
                    base_mode=BaseMode.CUSTOM_MODE_ENABLED,
                    custom_mode=custom_mode(Px4MainMode.AUTO, Px4AutoSubMode.LOITER),
                    system_status=MavState.STANDBY,
                )
            )
        elif name == "attitude":
            self.link.send(Attitude(time_boot_ms=ms, roll=0.0, pitch=0.0, yaw=0.0))
        elif name == "estimate":
            noisy = self.position_world + self._rng.normal(0, self.noise, 3)
            self.link.send(
                LocalPositionNed(
                    time_boot_ms=int((t - self.latency) * 1e3),
                    pos_ned=tuple(ned_from_world(noisy)),
                    vel_ned=(0.0, 0.0, 0.0),
                )
            )
        else:
            self.link.send(
                Odometry(
                    time_usec=ms * 1000,
                    pos_ned=tuple(ned_from_world(self.position_world)),
                    q_ned_frd=(float("nan"),) * 4,
                    estimator_type=EstimatorType.MOCAP,
                ),
                via=MOCAP,
            )


def choose(position: PositionSource, **vehicle) -> tuple[Runner, SourceChoice]:
    """Connect a runner to a `StreamingVehicle`, choose its source, converge."""
    config = FlyConfig(
        mission="table_4_2",
        connect="udpin:127.0.0.1:0",
        sysid=1,
        position=position,
        preflight_timeout_s=2.0,
    )
    runner = Runner(config)
    fake = StreamingVehicle(runner.link.local_address[1], **vehicle)
    runner.session.receivers.append(fake.pump)
    try:
        runner.phases.connect()
        choice = choose_source(runner.session, config.preflight_timeout_s)
        runner.session.tick_until(
            runner.session.estimate_ready, 2.0, Outcome.PREFLIGHT_FAILED, "no estimate"
        )
    finally:
        runner.vehicle.close()
        fake.link.close()
    return runner, choice


def test_auto_flies_on_mocap_when_it_streams():
    runner, choice = choose(PositionSource.AUTO, mocap_hz=100.0)
    assert choice.source is PositionSource.MOCAP and choice.stream == MOCAP_STREAM
    assert runner.observer.params == ObserverParams()  # the settings of before
    assert choice.describe().startswith(
        "position source: mocap (ODOMETRY/MOCAP, --position auto): 100 Hz"
    )


def test_auto_flies_on_the_vehicles_estimate_at_its_rate_and_latency():
    """No mocap: LOCAL_POSITION_NED at 25 Hz, 80 ms late, 4 mm noise, measured."""
    runner, choice = choose(
        PositionSource.AUTO,
        mocap_hz=0.0,
        estimate_hz=25.0,
        estimate_latency_s=0.08,
        estimate_noise_m=0.004,
    )
    assert choice.source is PositionSource.VEHICLE
    info = choice.to_json()
    assert info["stream"] == LOCAL_POSITION_STREAM
    assert info["measurement_std_from"] == "measured"
    assert info["rate_hz"] == pytest.approx(25.0, rel=0.15)
    assert info["latency_s"] == pytest.approx(0.08, abs=0.02)
    params = runner.observer.params
    assert params.measurement_std == pytest.approx(0.004, rel=0.4)  # the spread
    assert params.max_fix_delay_s >= 0.16  # the default 50 ms would drop them all
    assert params.stale_after_s == pytest.approx(3 / info["rate_hz"])
    est = runner.session.estimate(runner.session.now())
    assert est.converged and not est.stale and est.out_of_order == 0
    assert np.allclose(est.position_world, [-1.0, -1.0, 0.0], atol=0.01)


def test_mocap_asked_for_but_absent_fails_preflight_naming_what_was_heard():
    with pytest.raises(FlightEnded) as ended:
        choose(PositionSource.MOCAP, mocap_hz=0.0)
    assert ended.value.outcome is Outcome.PREFLIGHT_FAILED
    assert "no position source within 2 s: --position mocap" in ended.value.reason
    assert "'LOCAL_POSITION_NED':" in ended.value.reason


def test_vehicle_asked_for_ignores_a_streaming_mocap():
    runner, choice = choose(PositionSource.VEHICLE, mocap_hz=100.0)
    assert choice.source is PositionSource.VEHICLE
    assert choice.stream == runner.state.positions.stream == LOCAL_POSITION_STREAM
