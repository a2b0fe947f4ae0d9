"""The tick loop on the vehicle's clock, and the faults that end a flight.

A `Session` over a real `VehicleLink` on loopback; the vehicle is this
process: a `protocol.link.UdpLink` that streams telemetry stamped with the
wall clock (a vehicle in real time) and takes what the runner sends. It is
pumped through the session's own ``receivers`` hook, which the loop calls
after every receive, so no thread is needed and a test is a few tenths of
a second.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest

from offboard.flight.config import FlyConfig
from offboard.flight.link.mavlink_phases import command_until
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_link import VehicleLink
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.session import RETRY_S, Session
from offboard.flight.summary import FlightLog
from offboard.flight.takeover import hold_current_state
from offboard.guidance.step import Guidance, Setpoint
from offboard.guidance.thrust_map import load_thrust_map
from offboard.mission.file import load_mission
from protocol.codec import Codec
from protocol.enums import (
    TYPE_MASK_ATTITUDE,
    EstimatorType,
    MavAutopilot,
    MavCmd,
    MavComponent,
    MavType,
)
from protocol.frames import ned_from_world
from protocol.link import UdpLink
from protocol.messages import (
    Attitude,
    CommandLong,
    Heartbeat,
    Odometry,
    SetAttitudeTarget,
)
from protocol.modes import (
    BaseMode,
    MavState,
    Px4AutoSubMode,
    Px4MainMode,
    px4_custom_mode,
)

GRAVITY = np.array([0.0, 0.0, -9.81])
PERIOD = 0.01
"""The runner's setpoint interval at its default 100 Hz, vehicle s."""
LEVEL_SETPOINT = Setpoint(
    q_ned_frd=np.array([1.0, 0.0, 0.0, 0.0]),
    thrust=0.5,
    type_mask=TYPE_MASK_ATTITUDE,
    body_yaw_rate_frd=0.0,
    u_world=np.array([0.0, 0.0, 9.81]),
    e_pos=np.zeros(3),
    saturated=False,
)


class LoopbackVehicle:
    """Vehicle 1 in this process: telemetry at 100 Hz, real time, mocap included.

    Attributes:
        mode: the PX4 (main, sub) mode its heartbeat reports.
        armed: what its heartbeat says.
        talking: it sends telemetry (False: silent).
        fixes: it sends motion-capture fixes (ODOMETRY).
        fix_latency_s: how old a fix's stamp is when it is sent, s (a lab's
            motion capture: about 10 ms).
        position_world: where it is, m.
        setpoints, commands: what it received from the runner.
    """

    def __init__(self, runner_port: int) -> None:
        self.link = UdpLink(
            f"udpout:127.0.0.1:{runner_port}", Codec(1, MavComponent.AUTOPILOT)
        )
        self.mocap = Codec(1, MavComponent.VISUAL_INERTIAL_ODOMETRY)
        self.mode: tuple[int, int] = (Px4MainMode.OFFBOARD, 0)
        self.armed = True
        self.talking = True
        self.fixes = True
        self.fix_latency_s = 0.0
        self.position_world = np.array([0.5, -0.2, 1.2])
        self.setpoints: list[SetAttitudeTarget] = []
        self.commands: list[CommandLong] = []
        self._t0 = time.monotonic() - 20.0  # booted 20 s ago
        self._next = 0.0
        self._next_beat = 0.0

    def t(self) -> float:
        """Its clock: vehicle s since boot."""
        return time.monotonic() - self._t0

    def pump(self) -> None:
        """Send what is due, take what arrived."""
        for rx in self.link.recv(0.0):
            if isinstance(rx.message, SetAttitudeTarget):
                self.setpoints.append(rx.message)
            elif isinstance(rx.message, CommandLong):
                self.commands.append(rx.message)
        t = self.t()
        if not self.talking or t < self._next:
            return
        self._next = t + PERIOD
        if t >= self._next_beat:
            self._next_beat = t + 0.1
            self.link.send(self._heartbeat())
        ms = int(t * 1e3)
        self.link.send(Attitude(time_boot_ms=ms, roll=0.0, pitch=0.0, yaw=0.0))
        if self.fixes:
            fix = Odometry(time_usec=int((t - self.fix_latency_s) * 1e6),
                           pos_ned=tuple(ned_from_world(self.position_world)),
                           q_ned_frd=(float("nan"),) * 4,
                           estimator_type=EstimatorType.MOCAP)  # fmt: skip
            self.link.send(fix, via=self.mocap)

    def beat_now(self) -> None:
        """The next pump sends a heartbeat (a mode change shows at once)."""
        self._next_beat = 0.0

    def _heartbeat(self) -> Heartbeat:
        base = BaseMode.CUSTOM_MODE_ENABLED
        if self.armed:
            base |= BaseMode.SAFETY_ARMED
        return Heartbeat(type=MavType.QUADROTOR, autopilot=MavAutopilot.PX4,
                         base_mode=base, custom_mode=px4_custom_mode(*self.mode),
                         system_status=MavState.ACTIVE)  # fmt: skip


@pytest.fixture()
def flight() -> Iterator[tuple[Session, LoopbackVehicle]]:
    """A session heard from its vehicle, its observer on the first fixes."""
    config = FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0", sysid=1)
    link = VehicleLink(config.connect, config.sysid, Rejections())
    session = Session(config, link, FlightLog("table_4_2", "cf1-2014"),
                      threading.Event(), GRAVITY)  # fmt: skip
    vehicle = LoopbackVehicle(link.link.local_address[1])
    session.receivers.append(vehicle.pump)
    try:
        deadline = time.monotonic() + 2.0
        while not link.state.clock.synced:  # the loop runs on the vehicle's clock
            assert time.monotonic() < deadline, "the session heard no vehicle"
            session.receive(0.005)
        heard = lambda t: session.observer.initialized and link.state.armed  # noqa: E731
        session.tick_until(heard, 2.0, Outcome.NO_VEHICLE, "no fix")
        yield session, vehicle
    finally:
        link.close()
        vehicle.link.close()


def test_ticks_are_sent_every_period_of_vehicle_time(flight):
    session, vehicle = flight
    start = session.now()
    session.tick_until(
        lambda t: t >= start + 0.3, 5.0, None, "", lambda t: LEVEL_SETPOINT
    )
    for _ in range(3):
        session.receive(0.01)  # the last setpoints reach the vehicle
    stamps = np.array([sp.time_boot_ms for sp in vehicle.setpoints]) * 1e-3
    assert 15 <= len(stamps) <= 31  # 0.3 s at 100 Hz (a late tick is skipped)
    steps = np.diff(stamps)
    assert np.median(steps) == pytest.approx(PERIOD, abs=1e-3)
    assert np.all(steps > 0)
    assert 0.15 <= stamps[-1] - stamps[0] <= 0.3 + PERIOD  # late ticks are skipped
    loop = session.log.loop.summary()
    assert loop.ticks == len(stamps)
    assert loop.rate_hz == pytest.approx(100.0, rel=0.2)
    sp = vehicle.setpoints[0]
    assert sp.thrust == pytest.approx(0.5) and sp.type_mask == TYPE_MASK_ATTITUDE


def test_without_a_setpoint_source_it_only_listens(flight):
    session, vehicle = flight
    start = session.now()
    session.tick_until(lambda t: t >= start + 0.1, 5.0, None, "")
    session.receive(0.02)
    assert vehicle.setpoints == [] and session.log.loop.ticks == 0


def test_a_phase_over_its_time_ends_or_ends_the_flight(flight):
    session, _ = flight
    start = session.now()
    session.tick_until(lambda t: False, 0.1, None, "")  # the end of the phase
    assert session.now() - start == pytest.approx(0.1, abs=0.05)
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 0.1, Outcome.ARM_REJECTED, "not armed")
    assert ended.value.outcome is Outcome.ARM_REJECTED
    assert ended.value.reason == "not armed within 0.1 s"


def test_silence_ends_the_flight_as_telemetry_lost(flight):
    session, vehicle = flight
    vehicle.talking = False
    silent_from = session.now()
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 5.0, None, "", lambda t: LEVEL_SETPOINT)
    assert ended.value.outcome is Outcome.TELEMETRY_LOST
    silence = float(ended.value.reason.split("for ")[1].split(" s")[0])
    assert 0.5 < silence < 0.5 + 0.05  # the limit, a few ticks late at most
    assert session.now() - silent_from == pytest.approx(0.5, abs=0.06)


def test_in_flight_the_vehicle_leaving_offboard_is_offboard_lost(flight):
    session, vehicle = flight
    session.in_flight = True
    vehicle.mode = (Px4MainMode.AUTO, Px4AutoSubMode.LOITER)
    vehicle.beat_now()
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 2.0, None, "", lambda t: LEVEL_SETPOINT)
    assert ended.value.outcome is Outcome.OFFBOARD_LOST
    assert ended.value.reason == "vehicle in AUTO.LOITER"


def test_in_flight_silence_is_telemetry_lost_though_the_fixes_age_first(flight):
    """All silent: TELEMETRY_LOST, though the fixes' age passes its limit first.

    The last fix was stamped 30 ms before it was sent: its age passes the
    stale limit before the silence passes the telemetry timeout, yet the
    cause named is the silence (both stopped together).
    """
    session, vehicle = flight
    vehicle.fix_latency_s = 0.03
    session.receive(0.1)
    session.in_flight = True
    vehicle.talking = False
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 5.0, None, "", lambda t: LEVEL_SETPOINT)
    assert ended.value.outcome is Outcome.TELEMETRY_LOST, ended.value.reason
    silence = float(ended.value.reason.split("for ")[1].split(" s")[0])
    assert 0.5 < silence < 0.5 + 0.05


def test_in_flight_no_fix_for_the_stale_limit_is_estimator_stale(flight):
    session, vehicle = flight
    session.in_flight = True
    vehicle.fixes = False  # telemetry goes on: only the motion capture is gone
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 5.0, None, "", lambda t: LEVEL_SETPOINT)
    assert ended.value.outcome is Outcome.ESTIMATOR_STALE
    age = float(ended.value.reason.split("for ")[1].split(" s")[0])
    assert 0.5 < age < 0.5 + 0.05


def test_on_the_ground_a_mode_change_is_no_fault(flight):
    session, vehicle = flight
    vehicle.mode = (Px4MainMode.AUTO, Px4AutoSubMode.LOITER)
    vehicle.fixes = False
    start = session.now()
    session.tick_until(lambda t: t >= start + 0.6, 5.0, None, "")
    assert session.vehicle.state.mode == "AUTO.LOITER"


def test_a_stop_before_take_off_is_interrupted(flight):
    session, _ = flight
    session.stop.set()
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 5.0, None, "")
    assert ended.value.outcome is Outcome.INTERRUPTED
    assert ended.value.reason == "interrupted before take-off"
    session.log.armed_t = 1.0  # in the air a stop is the runner's to handle
    start = session.now()
    session.tick_until(lambda t: t >= start + 0.05, 5.0, None, "")


def test_a_command_is_repeated_until_it_takes_effect(flight):
    session, vehicle = flight
    session.config = dataclasses.replace(session.config, mode_timeout_s=1.2)
    command_until(
        session, session.vehicle, MavCmd.COMPONENT_ARM_DISARM, (1.0,),
        lambda: len(vehicle.commands) >= 2, Outcome.ARM_REJECTED,
        lambda t: LEVEL_SETPOINT,
    )  # fmt: skip
    first, second = vehicle.commands
    assert first.command == MavCmd.COMPONENT_ARM_DISARM and first.param1 == 1.0
    streamed = [sp.time_boot_ms for sp in vehicle.setpoints]
    assert len(streamed) >= 0.8 * RETRY_S / PERIOD  # setpoints went on meanwhile
    with pytest.raises(FlightEnded) as ended:
        command_until(
            session, session.vehicle, MavCmd.DO_SET_MODE, (1.0, 6.0), lambda: False,
            Outcome.OFFBOARD_REJECTED, lambda t: LEVEL_SETPOINT,
        )  # fmt: skip
    assert ended.value.outcome is Outcome.OFFBOARD_REJECTED
    code = int(MavCmd.DO_SET_MODE)
    assert ended.value.reason == f"command {code} not accepted within 1.2 s"
    for _ in range(3):
        session.receive(0.01)
    set_mode = [c for c in vehicle.commands if c.command == MavCmd.DO_SET_MODE]
    assert len(set_mode) == 3  # at 0, 0.5 and 1.0 s (RETRY_S)
    assert set_mode[0].param2 == 6.0


def test_hold_current_state_commands_hover_where_the_vehicle_is(flight):
    """The takeover's setpoints: no jump (hover thrust, level), until it disarms."""
    session, vehicle = flight
    mission = load_mission("table_4_2")
    thrust_map = load_thrust_map("cf1-2014")
    guidance = Guidance(mission.vehicle, thrust_map)
    hold = hold_current_state(session, guidance, mission.gravity)
    start = session.now()
    session.tick_until(lambda t: t >= start + 0.2, 5.0, None, "", hold)
    assert len(vehicle.setpoints) >= 15
    hover = thrust_map.normalized_from_force(mission.vehicle.mass * 9.81)
    for sp in vehicle.setpoints:
        assert sp.thrust == pytest.approx(hover, rel=0.02)
        np.testing.assert_allclose(np.abs(sp.q_ned_frd[1:3]), 0.0, atol=0.01)  # level
    est = session.estimate(session.now())
    np.testing.assert_allclose(est.position_world, vehicle.position_world, atol=0.005)
    vehicle.armed = False
    vehicle.beat_now()
    with pytest.raises(FlightEnded) as ended:
        session.tick_until(lambda t: False, 2.0, None, "", hold)
    assert ended.value.outcome is Outcome.TAKEN_OVER
    assert ended.value.reason == "vehicle landed and disarmed by itself"
