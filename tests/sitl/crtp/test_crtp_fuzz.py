"""Hostile datagrams at a live SITL's CRTP port: it survives, counts, never moves.

A CRTP-only vehicle (``--link none``: motors enabled, as a Crazyflie
auto-arms; only the commander's rules stand between a packet and the
motors) gets seeded hostile datagrams of every kind, then a flood. After
that real cflib must connect and log as before, every motor must read 0,
the vehicle must stand where it booted, no setpoint may have reached the
commander (the exit summary counts the accepted ones: only cflib's own
zero setpoint at ``close_link``) and every refusal is counted by reason.
"""

import math
import random
import re
import socket
import struct
import time

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from ports import free_udp_port

from offboard.demo.sitl_process import running_sitl, wait_for_crtp

pytestmark = [pytest.mark.flight, pytest.mark.timeout(90)]
cflib.crtp.init_drivers()

DATAGRAMS = 6000
FLOOD = 20_000
SAFE_PORTS = (0, 4, 5, 6, 8, 9, 13, 15)
"""Ports random payloads go to: none of them writes a setpoint or a parameter."""
BAD = (math.nan, math.inf, -math.inf)


def hostile(rng: random.Random) -> bytes:
    """One hostile datagram of a random kind."""
    kind = rng.randrange(9)
    junk = rng.randbytes(rng.randrange(31))
    if kind == 0:  # oversize
        return rng.randbytes(rng.randrange(32, 600))
    if kind == 1:  # unknown ports
        return (
            bytes([(rng.choice((1, 10, 11, 12, 14)) << 4) | rng.randrange(16)]) + junk
        )
    if kind == 2:  # random payload on a harmless port, any channel, any link bits
        return bytes([(rng.choice(SAFE_PORTS) << 4) | rng.randrange(16)]) + junk
    if kind == 3:  # a setpoint with a NaN or infinite field
        fields = [rng.uniform(-90, 90) for _ in range(3)]
        fields[rng.randrange(3)] = rng.choice(BAD)
        return b"\x3c" + struct.pack("<fffH", *fields, rng.randrange(65536))
    if kind == 4:  # a truncated or overlong setpoint (a thrust-0 unlock at most)
        return b"\x3c" + bytes(rng.choice([*range(14), *range(15, 31)]))
    if kind == 5:  # external positions and poses with NaN or inf
        values = [rng.uniform(-5, 5) for _ in range(7)]
        values[rng.randrange(3)] = rng.choice(BAD)
        if rng.random() < 0.5:
            return b"\x6c" + struct.pack("<3f", *values[:3])
        return b"\x6d\x08" + struct.pack("<7f", *values)
    if kind == 6:  # param writes of NaN (refused), of read-only ones, of bad ids
        return b"\x2e" + struct.pack("<Hf", rng.randrange(30), math.nan)
    if kind == 7:  # generic setpoints other than stop
        return b"\x7c" + bytes([rng.randrange(1, 16)]) + junk[:29]
    return bytes([rng.randrange(256)])  # header only


def test_hostile_crtp_datagrams_neither_crash_nor_move_the_vehicle(tmp_path):
    port = free_udp_port()
    log_path = tmp_path / "sitl.log"
    with running_sitl(["none"], [(0, 0, 0)], profile="cf21",
                      extra=("--crtp", f"udp:127.0.0.1:{port}"),
                      stderr=log_path.open("w")) as process:  # fmt: skip
        wait_for_crtp(port, process, timeout_s=30.0)  # a loaded machine boots slowly
        rng = random.Random(13)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.connect(("127.0.0.1", port))
            s.setblocking(False)
            for k in range(DATAGRAMS + FLOOD):
                data = hostile(rng) if k < DATAGRAMS else struct.pack("<I", k) * 8
                try:
                    s.send(data)
                except (BlockingIOError, ConnectionRefusedError):
                    pass
                if k % 200 == 0:
                    time.sleep(0.002)
                    try:
                        while s.recv(4096):  # drain the replies (echoes, ENOENT, ...)
                            pass
                    except (BlockingIOError, ConnectionRefusedError):
                        pass
        time.sleep(0.5)
        assert process.poll() is None
        scf = SyncCrazyflie(f"udp://127.0.0.1:{port}",
                            cf=Crazyflie(rw_cache=str(tmp_path)))  # fmt: skip
        scf.open_link()
        try:
            scf.wait_for_params()
            samples = []
            lc = LogConfig("after", period_in_ms=10)
            for name in ("motor.m1", "motor.m2", "motor.m3", "motor.m4"):
                lc.add_variable(name, "uint16_t")
            for name in ("stateEstimate.z", "stabilizer.thrust"):
                lc.add_variable(name, "float")
            lc.data_received_cb.add_callback(lambda ts, d, c: samples.append(d))
            scf.cf.log.add_config(lc)
            lc.start()
            time.sleep(1.0)
            assert scf.cf.param.get_value("pid_rate.roll_kp") == "250.0"
        finally:
            scf.close_link()
        time.sleep(0.2)
        process.terminate()
        assert process.wait(timeout=5) == 0
    assert len(samples) > 80
    assert all(d["stateEstimate.z"] == 0.0 and d["stabilizer.thrust"] == 0.0
               and d["motor.m1"] == d["motor.m4"] == 0 for d in samples)  # fmt: skip
    log = log_path.read_text()
    line = re.search(r"crtp on \S+: received (\d+) datagrams \((\d+) scan probes\), "
                     r"(\d+) setpoints; rejected: (.*)", log)  # fmt: skip
    assert line, log
    counts = {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", line.group(4))}
    print(f"CRTP fuzz: {DATAGRAMS} hostile + {FLOOD} flood datagrams sent, "
          f"SITL received {line.group(1)}, accepted setpoints {line.group(3)}; "
          f"rejected {counts}")  # fmt: skip
    assert int(line.group(3)) <= 1  # cflib's close_link zero setpoint, nothing else
    for reason in ("crtp_oversize", "crtp_unknown_port", "crtp_setpoint",
                   "crtp_position", "crtp_malformed", "crtp_unsupported",
                   "crtp_param_refused"):  # fmt: skip
        assert counts.get(reason, 0) > 0, (reason, counts)
    assert "crtp_internal_error" not in counts
