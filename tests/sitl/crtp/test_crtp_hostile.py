"""Hostile datagrams at the CRTP server, in-process: counted, never a crash or a motor.

Hypothesis (bounded, derandomized) draws random bytes, truncated and
oversize packets, every port and channel, setpoints and positions with
NaN/inf, and bad log and param requests; the vehicle is stepped between
them. No datagram may raise, none may reach the commander unless it is a
well-formed finite setpoint, and the motors stay off throughout: the
vehicle boots thrust-locked and none of these draws is a well-formed
zero-thrust setpoint, the only packet that releases the lock.
"""

import math
import struct

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from protocol.crtp.packet import decode_packet

EXAMPLES = 400
ports = st.integers(0, 15)
channels = st.integers(0, 3)
headers = st.builds(lambda p, c, link: (p << 4) | (link << 2) | c, ports, channels,
                    st.integers(0, 3))  # fmt: skip
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])
finite_or_not = st.one_of(st.floats(width=32), non_finite)


@st.composite
def bad_setpoint(draw) -> bytes:
    fields = [draw(finite_or_not) for _ in range(3)]
    fields[draw(st.integers(0, 2))] = draw(non_finite)
    return b"\x3c" + struct.pack("<fffH", *fields, draw(st.integers(1, 65535)))


@st.composite
def bad_position(draw) -> bytes:
    values = [draw(finite_or_not) for _ in range(7)]
    values[draw(st.integers(0, 6))] = draw(non_finite)
    if draw(st.booleans()):
        return b"\x6c" + struct.pack("<3f", *values[:3])
    return b"\x6d\x08" + struct.pack("<7f", *values)


hostile = st.one_of(
    st.binary(max_size=64),  # random
    st.binary(min_size=32, max_size=600),  # oversize
    st.builds(lambda h, p: bytes([h]) + p, headers, st.binary(max_size=30)),
    st.builds(lambda h: bytes([h]), headers),  # header only
    st.binary(max_size=13).map(lambda b: b"\x3c" + b),  # truncated setpoint
    bad_setpoint(),
    bad_position(),
    st.binary(max_size=30).map(lambda b: b"\x5d" + b),  # log control
    st.binary(max_size=30).map(lambda b: b"\x2e" + b),  # param write
    st.binary(max_size=30).map(lambda b: b"\x2f" + b),  # param misc
    st.binary(max_size=30).map(lambda b: b"\x7c" + b),  # generic setpoints
)


def test_hostile_datagrams_are_counted_and_never_drive_a_motor(server, vehicle):
    seen = []

    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
              database=None, suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(hostile)
    def fuzz(datagram: bytes) -> None:
        replies = server.handle(datagram, vehicle.t)
        for r in replies:
            assert len(r) <= 31
            decode_packet(r)
        if vehicle.last_setpoint is not None:
            sp = vehicle.last_setpoint
            assert all(
                map(math.isfinite, (sp.roll_deg, sp.pitch_deg, sp.yaw_rate_deg_s))
            )
        vehicle.step(2)
        seen.append(max(vehicle.motor_commands))

    fuzz()
    assert "crtp_internal_error" not in server.rejected
    assert (
        max(seen) == 0
    )  # thrust locked: random bytes never carry a zero-thrust unlock
    for reason in ("crtp_setpoint", "crtp_position", "crtp_malformed",
                   "crtp_unknown_port", "crtp_oversize"):  # fmt: skip
        assert server.rejected[reason] > 0, (reason, server.rejected)
    print(f"in-process fuzz: {EXAMPLES} datagrams, rejected {dict(server.rejected)}")
