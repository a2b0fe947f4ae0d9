"""Hostile input at the runner's port: no crash, no stall, no change of state."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from fly_harness import sitl_and_runner
from hostile import KINDS, HostileDatagrams
from hypothesis import given, settings
from hypothesis import strategies as st
from udp_relay import Relay

from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_state import VehicleState
from protocol.codec import Codec
from protocol.enums import EstimatorType, MavAutopilot, MavComponent, MavType
from protocol.link import UdpLink
from protocol.messages import (
    Attitude,
    AttitudeQuaternion,
    Heartbeat,
    LocalPositionNed,
    Odometry,
)
from protocol.modes import (
    BaseMode,
    MavState,
    Px4AutoSubMode,
    Px4MainMode,
    px4_custom_mode,
)

pytestmark = pytest.mark.timeout(120)

VEHICLE = Codec(1, MavComponent.AUTOPILOT)
MOCAP = Codec(1, MavComponent.VISUAL_INERTIAL_ODOMETRY)


def px4_heartbeat(
    base_mode: int = 0, custom_mode: int = 0, state: MavState = MavState.STANDBY
) -> Heartbeat:
    """A PX4 quadrotor's HEARTBEAT (by default standby, no mode)."""
    return Heartbeat(
        type=MavType.QUADROTOR,
        autopilot=MavAutopilot.PX4,
        base_mode=base_mode,
        custom_mode=custom_mode,
        system_status=state,
    )


def _synced_state() -> tuple[VehicleState, Codec, list[str]]:
    """A state that has heard a vehicle at t = 10 s, and the runner's codec."""
    lines: list[str] = []
    state = VehicleState(None, Rejections(lines.append))
    runner = Codec(245, 191)
    good = [
        VEHICLE.encode(px4_heartbeat(
            BaseMode.CUSTOM_MODE_ENABLED | BaseMode.SAFETY_ARMED,
            px4_custom_mode(Px4MainMode.OFFBOARD), MavState.ACTIVE,
        )),
        VEHICLE.encode(Attitude(time_boot_ms=10_000, roll=0.01, pitch=-0.02, yaw=0.5)),
        VEHICLE.encode(AttitudeQuaternion(time_boot_ms=10_000,
                                          q_ned_frd=(1.0, 0.0, 0.0, 0.0))),
        VEHICLE.encode(LocalPositionNed(time_boot_ms=10_000, pos_ned=(1.0, 2.0, -1.5),
                                        vel_ned=(0.1, 0.0, 0.0))),
        MOCAP.encode(Odometry(time_usec=10_000_000, pos_ned=(1.0, 2.0, -1.5),
                              q_ned_frd=(float("nan"),) * 4,
                              estimator_type=EstimatorType.MOCAP)),
    ]  # fmt: skip
    good[1:1] = [good[1]] * 20  # a vehicle is taken for one once it streams
    for frame in good:
        for rx in runner.decode(frame):
            state.accept(rx, 0.0)
    return state, runner, lines


def _snapshot(state: VehicleState) -> tuple:
    return (
        state.system_id, state.armed, state.mode, state.landed, state.yaw_world,
        tuple(state.q_ned_frd), tuple(state.position_world),
        tuple(state.velocity_world), state.last_telemetry_t, len(state.fixes),
        len(state.acks),
    )  # fmt: skip


def test_hostile_datagrams_change_nothing_and_are_counted_by_reason():
    """20,000 datagrams of every kind: the state is as before, rejections named."""
    state, codec, lines = _synced_state()
    before = _snapshot(state)
    hostile = HostileDatagrams(1, seed=7, vehicle_time_s=lambda: 10.0)
    for _ in range(20_000):
        for rx in codec.decode(hostile.next()):
            state.accept(rx, 0.0)
    assert _snapshot(state) == before
    assert all(n > 2000 for n in hostile.sent.values()), hostile.sent
    counts = state.rejections.counts
    for reason in ("non_finite:ATTITUDE", "non_finite:ODOMETRY",
                   "out_of_range:ATTITUDE_QUATERNION", "time_jump:LOCAL_POSITION_NED",
                   "wrong_sysid:HEARTBEAT", "wrong_sysid:ODOMETRY"):  # fmt: skip
        assert counts[reason] > 50, (reason, dict(counts))
    for reason in ("bad_crc", "truncated", "garbage", "unknown_id"):
        assert codec.rejected[reason] > 500, dict(codec.rejected)
    # logged once per reason (the wall clock did not move on by 5 s)
    assert len(lines) == len(counts)
    assert all(line.startswith("rejected ") for line in lines)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=300), max_size=20))
def test_arbitrary_bytes_never_raise_nor_change_the_state(datagrams):
    state, codec, _ = _synced_state()
    before = _snapshot(state)
    for data in datagrams:
        for rx in codec.decode(data):
            state.accept(rx, 0.0)
    assert _snapshot(state) == before


def test_repeated_and_older_fixes_are_refused():
    """A duplicated or reordered mocap fix is counted, not fused twice."""
    state, codec, _ = _synced_state()
    state.take_fixes()
    for t_us in (10_000_000, 9_990_000, 10_010_000):
        frame = MOCAP.encode(Odometry(time_usec=t_us, pos_ned=(1.0, 2.0, -1.5),
                                      q_ned_frd=(float("nan"),) * 4,
                                      estimator_type=EstimatorType.MOCAP))  # fmt: skip
        for rx in codec.decode(frame):
            state.accept(rx, 0.0)
    assert [f.t for f in state.take_fixes()] == [10.01]
    assert state.rejections.counts["old_fix:ODOMETRY"] == 2


def test_rejection_log_is_rate_limited():
    now = [0.0]
    lines: list[str] = []
    rej = Rejections(lines.append, interval_s=5.0, wall=lambda: now[0])
    for k in range(1001):
        now[0] = k * 0.01  # 10 s of wall time
        rej.reject("non_finite:ATTITUDE", "roll nan")
    assert rej.counts["non_finite:ATTITUDE"] == 1001
    assert lines[0] == "rejected non_finite:ATTITUDE: roll nan (further ones counted)"
    assert len(lines) == 3  # at 0, 5 and 10 s
    assert sum(int(line.split(": ")[1].split()[0]) for line in lines[1:]) == 1000


def _stranger(port: int, stop: threading.Event, sent: list[int]) -> None:
    """Believable frames of other systems from another address, till ``stop``."""
    codec = Codec(42, 1)
    beat = px4_heartbeat(
        BaseMode.CUSTOM_MODE_ENABLED,
        px4_custom_mode(Px4MainMode.AUTO, Px4AutoSubMode.LOITER),
    )
    with UdpLink(f"udpout:127.0.0.1:{port}", codec) as link:
        while not stop.is_set():
            link.send(beat)
            link.send(Attitude(time_boot_ms=0, roll=1.0, pitch=1.0, yaw=1.0))
            sent[0] += 2
            time.sleep(0.002)


@pytest.mark.flight
def test_fuzzed_flight_completes_unaffected():
    """Table 4.2 flown while hostile datagrams come from the vehicle's address.

    Through a relay that speaks from the vehicle's address, about 2,000
    hostile datagrams per second of every kind from before the runner picks
    its vehicle to the end, and a 2,000-datagram burst
    (flood) mid-mission; meanwhile a stranger on another port sends another
    vehicle's heartbeats. The flight completes within the tracking bound of
    the clean flight tests, the runner still talks to its vehicle, and the
    summary counts the rejections by reason.
    """
    holder: dict[str, Relay] = {}

    def via_relay(runner_port: int) -> int:
        holder["relay"] = Relay(runner_port)
        return holder["relay"].port

    stop = threading.Event()
    stranger_sent = [0]
    try:
        with sitl_and_runner("table_4_2", sitl_sends_to=via_relay) as flight:
            relay = holder["relay"]
            hostile = HostileDatagrams(
                1, seed=11, vehicle_time_s=lambda: relay.vehicle_t
            )
            thread, out = flight.run_in_thread()
            port = flight.runner.link.local_address[1]
            while not any("connected" in line for line in flight.log):
                assert thread.is_alive()
                for _ in range(20):  # while it picks its vehicle, too
                    relay.inject(hostile.next())
                time.sleep(0.01)
            stranger = threading.Thread(
                target=_stranger, args=(port, stop, stranger_sent)
            )
            stranger.start()
            # made beforehand: made in the burst it would hold the GIL from the
            # runner's thread (a test artefact, not a flood)
            burst = [hostile.next() for _ in range(2000)]
            while thread.is_alive():
                for _ in range(20):
                    relay.inject(hostile.next())
                time.sleep(0.01)
                if burst and any(" s mission " in line for line in flight.log):
                    for data in burst:
                        relay.inject(data)
                    burst = []
            thread.join(timeout=60)
            stop.set()
            stranger.join(timeout=5)
            peer = flight.runner.link.peer
    finally:
        stop.set()
        if "relay" in holder:
            holder["relay"].close()
    progress = [line for line in flight.log if line.startswith("t=")]
    assert out["outcome"] == "completed", (out["reason"], progress[-8:])
    assert out["tracking_rms_m"] < 0.15 and out["final_error_m"] < 0.05
    assert peer == ("127.0.0.1", relay.port)  # the stranger redirected nothing
    assert any(line == "connected to system 1" for line in flight.log)
    assert relay.injected > 10_000 and stranger_sent[0] > 1000
    assert all(hostile.sent[k] > 1000 for k in KINDS)
    rejected = out["rejected"]
    assert rejected["decode"]["bad_crc"] > 500
    assert rejected["input"]["non_finite:ODOMETRY"] > 50
    assert rejected["input"]["time_jump:ATTITUDE"] > 50
    assert rejected["input"]["wrong_sysid:HEARTBEAT"] > 500
    logged = [line for line in flight.log if line.startswith("rejected ")]
    assert len(logged) < 3 * (len(rejected["input"]) + len(rejected["decode"]))
    print(f"fuzzed flight: {relay.injected} hostile datagrams, rms "
          f"{1e3 * out['tracking_rms_m']:.1f} mm, rejected {rejected}")  # fmt: skip
    assert np.isfinite(out["flight_time_s"])


def test_a_pinned_link_hears_its_peer_only():
    """After pin_peer a stranger's valid frames never arrive nor redirect."""
    beat = px4_heartbeat()
    with (
        UdpLink("udpin:127.0.0.1:0", Codec(245, 191)) as runner,
        UdpLink(f"udpout:127.0.0.1:{runner.local_address[1]}", Codec(1, 1)) as vehicle,
        UdpLink(f"udpout:127.0.0.1:{runner.local_address[1]}", Codec(9, 1)) as other,
    ):
        vehicle.send(beat)
        assert [rx.src_system for rx in runner.recv(1.0)] == [1]
        runner.pin_peer(runner.peer_address(1, 1))
        other.send(beat)
        vehicle.send(beat)
        got = runner.recv(1.0) + runner.recv(0.2)
        assert [rx.src_system for rx in got] == [1]
        assert runner.peer == vehicle.local_address


def test_reordered_frames_are_not_counted_as_lost():
    codec = Codec(1, 1)
    encoded = [codec.encode(px4_heartbeat()) for _ in range(6)]
    with (
        UdpLink("udpin:127.0.0.1:0", Codec(245, 191)) as runner,
        UdpLink(f"udpout:127.0.0.1:{runner.local_address[1]}", Codec(1, 1)) as sender,
    ):
        for k in (0, 2, 1, 3, 5):  # 1 late, 4 lost
            sender.send_raw(encoded[k])
        got = []
        while len(got) < 5:
            got += runner.recv(1.0)
        assert runner.stats().peers[(1, 1)].lost == 1


def test_hostile_systems_do_not_get_picked_as_the_vehicle():
    """Random systems' heartbeats and telemetry: the vehicle is the one streaming."""
    state = VehicleState(None)
    codec = Codec(245, 191)
    hostile = HostileDatagrams(1, seed=5, vehicle_time_s=lambda: 10.0)
    beat = VEHICLE.encode(px4_heartbeat())
    for k in range(3000):
        data = hostile.next()
        if k >= 2000 and k % 20 == 0:  # the vehicle starts streaming late
            ms = 10_000 + k
            data = beat if k == 2000 else VEHICLE.encode(
                Attitude(time_boot_ms=ms, roll=0.0, pitch=0.0, yaw=0.0))  # fmt: skip
        for rx in codec.decode(data):
            state.accept(rx, 0.0)
    assert state.system_id == 1
