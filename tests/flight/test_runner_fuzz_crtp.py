"""Hostile datagrams on a live CRTP link, both ways, mid-flight.

A relay (``tools/crtp_relay.py``) sits between cflib and a CRTP-only SITL
and injects, from the very addresses each side talks to, seeded bad input:
toward the runner random and truncated datagrams, oversize ones, unknown
ports, junk on the log's control channel, log data of unknown blocks, the
runner's own log blocks truncated or with NaN / infinite floats at
believable stamps; toward the vehicle NaN / infinite / truncated / overlong
setpoints, NaN external positions, NaN parameter writes, unknown ports,
refused generic setpoints. Nothing believable is injected (no spoofing).
The flight must complete within the bounds of a clean one; the refusals are
counted on both sides; the vehicle's commander takes exactly the runner's
setpoints.
"""

import math
import random
import re
import struct
import time

import pytest
from crtp_harness import crtp_flight

from offboard.flight.link.crtp_telemetry import LOG_BLOCKS

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]
BAD = (math.nan, math.inf, -math.inf)
PER_BATCH = 2
"""Hostile datagrams each way every 5 ms of wall time (about 400/s each way)."""
SPEED = 1.0
"""Real time: this process runs cflib, the relay, the injector and the runner,
and a 0.3 s stall of it on a loaded machine is 0.9 s of vehicle time at the
harness's 3x, past the telemetry timeout (CI once saw tracking_diverged at
0.50 m so; a 0.3 s SIGSTOP of this process at 3x reproduces it)."""


def to_client(rng: random.Random, blocks: dict[int, int], vehicle_ms: int) -> bytes:
    """One hostile datagram for cflib: ``blocks`` the runner's ids -> float count."""
    kind = rng.randrange(8)
    junk = rng.randbytes(rng.randrange(31))
    stamp = ((vehicle_ms + rng.randrange(-20, 20)) % (1 << 24)).to_bytes(3, "little")
    block = rng.choice(list(blocks))
    if kind == 0:  # any header, any payload
        return bytes([rng.randrange(256)]) + junk
    if kind == 1:  # oversize
        return rng.randbytes(rng.randrange(32, 1500))
    if kind == 2:  # unknown ports
        return bytes([(rng.choice((1, 10, 11, 12, 14)) << 4) | rng.randrange(4)]) + junk
    if kind == 3:  # the runner's block, a float NaN or infinite
        values = [rng.uniform(-1, 1) for _ in range(blocks[block])]
        values[rng.randrange(len(values))] = rng.choice(BAD)
        return (
            b"\x52" + bytes([block]) + stamp + struct.pack(f"<{len(values)}f", *values)
        )
    if kind == 4:  # the runner's block, truncated
        cut = rng.randrange(4 * blocks[block])
        return b"\x52" + bytes([block]) + stamp + junk[:cut]
    if kind == 5:  # a block nobody created
        return b"\x52" + bytes([rng.randrange(10, 256)]) + stamp + junk[:20]
    if kind == 6:  # junk on the log's TOC and control channels
        return bytes([0x50 | rng.randrange(2)]) + junk
    return bytes([rng.randrange(256)])  # a header alone


def to_vehicle(rng: random.Random) -> bytes:
    """One hostile datagram for the vehicle: never a setpoint it may take."""
    kind = rng.randrange(7)
    junk = rng.randbytes(rng.randrange(31))
    if kind == 0:  # a setpoint with a NaN or infinite angle
        fields = [rng.uniform(-20, 20) for _ in range(3)]
        fields[rng.randrange(3)] = rng.choice(BAD)
        return b"\x30" + struct.pack("<fffH", *fields, rng.randrange(65536))
    if kind == 1:  # a setpoint truncated or overlong
        return b"\x30" + rng.randbytes(rng.choice([*range(1, 14), *range(15, 31)]))
    if kind == 2:  # external position with NaN
        values = [rng.uniform(-2, 2) for _ in range(3)]
        values[rng.randrange(3)] = rng.choice(BAD)
        return b"\x60" + struct.pack("<3f", *values)
    if kind == 3:  # a parameter write of NaN
        return b"\x2e" + struct.pack("<Hf", rng.randrange(30), math.nan)
    if kind == 4:  # generic setpoints other than stop
        return b"\x70" + bytes([rng.randrange(1, 16)]) + junk[:29]
    if kind == 5:  # unknown ports
        return bytes([(rng.choice((1, 10, 11, 12, 14)) << 4) | rng.randrange(4)]) + junk
    return rng.randbytes(rng.randrange(32, 600))  # oversize


def test_hostile_crtp_input_both_ways_in_flight(tmp_path):
    sitl_log = tmp_path / "sitl.log"
    with (
        sitl_log.open("w") as stderr,
        crtp_flight("table_4_2", relay=True, speed=SPEED, sitl_stderr=stderr) as flight,
    ):
        relay = flight.relay
        assert relay is not None
        thread, out = flight.run_in_thread()
        while not any("unlocked with zero setpoints" in x for x in flight.log):
            time.sleep(0.01)
            assert thread.is_alive(), flight.log[-5:]
        configs = flight.runner.vehicle.log_configs
        blocks = {lc.id: len(LOG_BLOCKS[name]) for name, lc in configs.items()}
        rng = random.Random(17)
        while thread.is_alive():
            for _ in range(PER_BATCH):
                relay.inject_to_client(to_client(rng, blocks, relay.vehicle_ms))
                relay.inject_to_vehicle(to_vehicle(rng))
            time.sleep(0.005)
        thread.join()
        sent = flight.runner.vehicle.setpoints_sent
        injected = relay.injected
    assert out["outcome"] == "completed", (out["reason"], out["loop"], flight.log[-6:])
    assert out["tracking_rms_m"] < 0.03 and out["tracking_max_m"] < 0.06
    assert out["final_error_m"] < 0.05
    refused = out["rejected"]["input"]
    assert refused.get("non_finite:estimate", 0) > 0
    assert refused.get("non_finite:attitude", 0) > 0
    report = re.search(r"crtp on \S+: received (\d+) datagrams \(\d+ scan probes\), "
                       r"(\d+) setpoints; rejected: (.*)",
                       sitl_log.read_text())  # fmt: skip
    assert report, sitl_log.read_text()[-2000:]
    counts = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", report.group(3))}
    assert sent <= int(report.group(2)) <= sent + 1  # + cflib's close_link zero
    for reason in ("crtp_setpoint", "crtp_position", "crtp_oversize",
                   "crtp_unknown_port", "crtp_unsupported"):  # fmt: skip
        assert counts.get(reason, 0) > 0, (reason, counts)
    assert "crtp_internal_error" not in counts
    print(f"CRTP in flight: {injected} hostile datagrams; runner refused "
          f"{refused}; vehicle took {report.group(2)} setpoints (runner sent "
          f"{sent}), refused {counts}; rms "
          f"{1e3 * out['tracking_rms_m']:.1f} mm")  # fmt: skip


def test_the_hostile_generators_stay_hostile():
    """No generated datagram is a setpoint the vehicle could take."""
    rng = random.Random(3)
    for _ in range(20_000):
        data = to_vehicle(rng)
        if len(data) > 31:
            continue  # oversize: refused whatever it holds
        if data[0] >> 4 == 3 and len(data) == 15:
            assert not all(map(math.isfinite, struct.unpack("<fff", data[1:13])))
        assert not (data[0] >> 4 == 7 and len(data) > 1 and data[1] == 0)  # stop
        assert data[0] >> 4 != 9  # supervisor (arming)
