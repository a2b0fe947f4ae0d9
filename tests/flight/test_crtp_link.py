"""The CRTP link's callbacks into the vehicle's state, on the tick thread.

No vehicle: cflib's objects are driven through their public callback API
(``LogConfig.data_received_cb``, ``Crazyflie.connection_lost``,
``packet_received`` / ``packet_sent``), as cflib's own threads would call
them, and `CrtpLink.receive` takes them in.
"""

import logging
import math
import struct
import threading

import numpy as np
import pytest
from cflib.crtp.crtpstack import CRTPPacket

from offboard.flight.link.crtp_link import CrtpLink, one_line, quiet_cflib
from offboard.flight.link.crtp_telemetry import (
    ATTITUDE_BLOCK,
    ESTIMATE_BLOCK,
    ESTIMATE_STREAM,
    LogClock,
)
from offboard.flight.link.rejections import Rejections
from offboard.flight.position_source import PositionFixes, PositionSource
from offboard.guidance.step import Setpoint
from protocol.crtp.packet_log import RECEIVED, SENT, read_packet_log
from protocol.crtp.payloads import RPYT, TIMESTAMP_MODULO
from protocol.frames import world_from_ned
from protocol.quaternion import q_rotate

URI = "udp://127.0.0.1:19850"


@pytest.fixture()
def link(tmp_path):
    link = CrtpLink(URI, Rejections(), tmp_path / "f.crtplog",
                    PositionFixes(PositionSource.VEHICLE))  # fmt: skip
    yield link
    link.close()


def estimate(x=0.1, y=-0.2, z=0.0, vx=0.0, vy=0.0, vz=0.0) -> dict[str, float]:
    values = (x, y, z, vx, vy, vz)
    names = ("x", "y", "z", "vx", "vy", "vz")
    return {f"stateEstimate.{n}": v for n, v in zip(names, values, strict=True)}


def attitude(roll=0.0, pitch=0.0, yaw=0.0, thrust=0.0, vbat=3.9) -> dict[str, float]:
    return {"stabilizer.roll": roll, "stabilizer.pitch": pitch,
            "stabilizer.yaw": yaw, "stabilizer.thrust": thrust,
            "pm.vbat": vbat}  # fmt: skip


def push(link: CrtpLink, block: str, ts_ms: int, data: dict[str, float]) -> None:
    """What cflib's Log does on its receive thread for one sample."""
    lc = link.log_configs[block]
    lc.data_received_cb.call(ts_ms, data, lc)


def test_estimate_samples_become_fixes_on_the_vehicle_clock(link):
    for k in range(30):
        push(link, ESTIMATE_BLOCK, 1000 + 10 * k, estimate(x=0.001 * k))
    link.receive(0.0)
    state = link.state
    assert state.clock.synced
    assert state.clock.now() == pytest.approx(1.29, abs=0.05)
    assert state.last_telemetry_t == pytest.approx(1.29)
    positions = state.positions
    assert positions.decide(1.3) == ESTIMATE_STREAM  # a vehicle stream
    fixes = positions.history(ESTIMATE_STREAM)
    assert [f.t for f in fixes] == pytest.approx([1.0 + 0.01 * k for k in range(30)])
    np.testing.assert_allclose(fixes[-1].position_world, [0.029, -0.2, 0.0])
    np.testing.assert_allclose(state.position_world, [0.029, -0.2, 0.0])


def test_callbacks_from_other_threads_reach_the_tick_thread(link):
    def cflib_thread(start: int) -> None:
        for k in range(100):
            push(link, ATTITUDE_BLOCK, start + 10 * k, attitude(yaw=30.0))

    threads = [threading.Thread(target=cflib_thread, args=(s,)) for s in (0, 5)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for _ in range(3):
        link.receive(0.01)
    assert link.telemetry.samples[ATTITUDE_BLOCK] == 200
    assert link.state.yaw_world == pytest.approx(math.radians(30.0))


def test_attitude_in_the_firmwares_signs(link):
    """stabilizer.pitch is the legacy pitch (+ nose up); yaw + counter-clockwise."""
    push(link, ATTITUDE_BLOCK, 500, attitude(roll=0.0, pitch=10.0, yaw=90.0,
                                             thrust=36000))  # fmt: skip
    link.receive(0.0)
    state = link.state
    assert state.yaw_world == pytest.approx(math.pi / 2)
    nose = world_from_ned(q_rotate(state.q_ned_frd, [1.0, 0.0, 0.0]))
    up = math.radians(10)
    np.testing.assert_allclose(nose, [0.0, math.cos(up), math.sin(up)], atol=1e-9)
    assert state.armed  # motors running
    assert link.state.battery_v == pytest.approx(3.9)


def test_landed_from_the_motors_and_the_estimate(link):
    push(link, ATTITUDE_BLOCK, 100, attitude(thrust=0))
    push(link, ESTIMATE_BLOCK, 100, estimate(z=0.002))
    link.receive(0.0)
    assert link.state.landed is True and not link.state.armed
    assert link.telemetry.ground_z == pytest.approx(0.002)
    push(link, ATTITUDE_BLOCK, 110, attitude(thrust=40000))
    push(link, ESTIMATE_BLOCK, 110, estimate(z=0.01, vz=0.02))
    link.receive(0.0)
    assert link.state.landed is True  # motors on, still on the ground
    push(link, ESTIMATE_BLOCK, 120, estimate(z=0.2, vz=0.0))
    link.receive(0.0)
    assert link.state.landed is False  # hovering
    push(link, ESTIMATE_BLOCK, 130, estimate(z=0.02, vz=-0.25))
    link.receive(0.0)
    assert link.state.landed is False  # still coming down
    push(link, ESTIMATE_BLOCK, 140, estimate(z=0.003, vz=-0.01))
    link.receive(0.0)
    assert link.state.landed is True  # down and stopped: touchdown


def test_unbelievable_samples_are_counted_and_change_nothing(link):
    push(link, ESTIMATE_BLOCK, 1000, estimate(x=0.5))
    push(link, ESTIMATE_BLOCK, 1010, estimate(x=math.nan))
    push(link, ESTIMATE_BLOCK, 1020, estimate(x=5000.0))
    push(link, ESTIMATE_BLOCK, 9000, estimate(x=0.7))  # 8 s ahead, at once
    push(link, ESTIMATE_BLOCK, 1000, estimate(x=0.6))  # not newer
    link.receive(0.0)
    assert link.rejected() == {"decode": {}, "input": {
        "non_finite:estimate": 1, "out_of_range:estimate": 1,
        "time_jump:estimate": 1, "old_fix:estimate": 1}}  # fmt: skip
    assert len(link.state.positions.history(ESTIMATE_STREAM)) == 1
    assert link.state.clock.now() < 1.5


def test_log_timestamps_unwrap_after_their_u24_ms():
    clock = LogClock()
    assert clock.seconds(TIMESTAMP_MODULO - 10) == pytest.approx(16777.206)
    clock.advance(TIMESTAMP_MODULO - 10)
    assert clock.seconds(5) == pytest.approx(16777.221)  # wrapped once
    clock.advance(5)
    assert clock.seconds(15) == pytest.approx(16777.231)


def test_one_forged_stamp_does_not_shift_the_clock(link):
    """A stamp half the u24 range off is refused and counts no wrap."""
    for k in range(10):
        push(link, ESTIMATE_BLOCK, 1000 + 10 * k, estimate())
    push(link, ESTIMATE_BLOCK, 1100 + TIMESTAMP_MODULO // 2 + 5, estimate())
    for k in range(10):
        push(link, ESTIMATE_BLOCK, 1100 + 10 * k, estimate())
    push(link, ESTIMATE_BLOCK, 1 << 23, estimate())  # a wrap, were it believed
    push(link, ESTIMATE_BLOCK, 1200, estimate())
    link.receive(0.0)
    assert link.rejected()["input"] == {"time_jump:estimate": 2}
    assert link.telemetry.samples[ESTIMATE_BLOCK] == 21
    assert link.state.last_telemetry_t == pytest.approx(1.2)


def test_a_lost_or_failed_connection_is_said_in_one_line(link):
    cflib_text = (
        "Error communicating with the Crazyflie\nException:[Errno 111] "
        "Connection refused\n\nTraceback (most recent call last):\n ..."
    )
    assert link.link_lost() is None
    link.cf.connection_lost.call(URI, cflib_text)
    link.receive(0.0)
    assert link.link_lost() == (
        "CRTP link lost: Error communicating with the Crazyflie: "
        "Exception:[Errno 111] Connection refused"
    )
    link.cf.connection_failed.call(URI, "Couldn't load link driver: boom\n\nTrace")
    link.receive(0.0)
    assert link.failure == "Couldn't load link driver: boom"
    assert one_line("a\n b \n\nc") == "a: b"


def test_every_packet_both_ways_goes_to_the_packet_log(link, tmp_path):
    sent = CRTPPacket(0x30, RPYT.pack(1.0, -2.0, 0.0, 30000))
    received = CRTPPacket(0x52, bytes([1, 10, 0, 0]))
    link.cf.packet_sent.call(sent)
    link.cf.packet_received.call(received)
    link.receive(0.0)
    link.close()
    packets = read_packet_log(tmp_path / "f.crtplog")
    assert [(p.direction, p.port, p.channel) for p in packets] == [
        (SENT, 3, 0), (RECEIVED, 5, 2)]  # fmt: skip
    assert RPYT.unpack(packets[0].payload) == (1.0, -2.0, 0.0, 30000)
    assert packets[0].unix_time_us <= packets[1].unix_time_us


def test_a_setpoint_that_cannot_be_sent_is_counted_not_sent(link):
    nan = Setpoint(np.array([1.0, 0.0, 0.0, 0.0]), math.nan, 7, 0.0, np.zeros(3),
                   np.zeros(3), False)  # fmt: skip
    link.send_setpoint(0.0, nan)
    assert link.setpoints_sent == 0
    assert link.rejected()["input"] == {"non_finite:setpoint": 1}


def test_a_stray_link_source_answer_does_not_restart_cflibs_setup(link):
    """A link-source answer makes cflib re-read the TOCs (a log reset on the vehicle).

    Once connected, the runner's link takes that continuation: counted, no
    packet sent (the vehicle's log blocks stay).
    """
    sent: list[CRTPPacket] = []
    link.cf.send_packet = lambda pk, *a, **k: sent.append(pk)
    try:
        link.cf.connected.call(URI)  # as cflib's connect does (starts its pings)
        stray = CRTPPacket(0xF1, b"not the magic")  # LINKCTRL, channel SOURCE
        for cb in [c for c in link.cf.incoming.cb if c.port == stray.port]:
            if cb.channel == (stray.channel & cb.channel_mask):
                cb.callback(stray)
        link.receive(0.0)
    finally:
        link.cf.link_statistics.stop()
    sent = [pk for pk in sent if pk.port != stray.port]  # the pings
    assert link.rejected()["input"] == {"unsolicited:platform": 1}
    assert sent == []  # no TOC fetch, no log reset


def test_cflib_makes_no_log_records_at_all():
    """Not even for a handler on cflib's own logger (pytest 9.2 puts one there).

    A malformed packet makes cflib log a traceback from its receive thread;
    formatted a few hundred times a second, that load sits under the GIL
    the tick loop shares.
    """
    seen: list[logging.LogRecord] = []

    class Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            seen.append(record)

    keep = Keep()
    logging.getLogger("cflib").addHandler(keep)
    try:
        quiet_cflib()
        try:
            raise struct.error("unpack requires a buffer of 4 bytes")
        except struct.error:
            logging.getLogger("cflib.crazyflie").exception(
                "Exception while doing callback"
            )
        logging.getLogger("cflib.crazyflie.log").warning(
            "Error no LogEntry to handle id=9"
        )
    finally:
        logging.getLogger("cflib").removeHandler(keep)
    assert seen == []
    assert not logging.getLogger("cflib.crtp.udpdriver").isEnabledFor(logging.CRITICAL)
