"""Real cflib 0.1.34 against a real SITL process over CRTP/UDP (flight tier).

Connect (the time it takes, measured), wait for the parameters, read and set
a controller gain (read back from the vehicle), a refused write, a 100 Hz
log configuration (the rate achieved, measured over 3 s), then a setpoint
flight on a CRTP-only vehicle: zero setpoint to unlock, hover-plus thrust
(it climbs, in its ``stateEstimate`` log), then silence: the firmware
watchdog levels out after 0.5 s (roll back to 0, thrust kept) and cuts
and locks after 2 s.
"""

import threading
import time
from contextlib import contextmanager

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from ports import free_udp_port

from offboard.demo.sitl_process import running_sitl, wait_for_crtp

pytestmark = [pytest.mark.flight, pytest.mark.timeout(90)]
cflib.crtp.init_drivers()

CF21_HOVER_PLUS = 42000
"""Counts: above the 29 g cf21's hover command (about 38 200)."""


@contextmanager
def vehicle(tmp_path, mavlink: bool = True):
    """A cf21 SITL with CRTP on a free port; yields (uri, process)."""
    port = free_udp_port()
    link = f"udpout:127.0.0.1:{free_udp_port()}" if mavlink else "none"
    with running_sitl([link], [(0, 0, 0)], profile="cf21",
                      extra=("--crtp", f"udp:127.0.0.1:{port}"),
                      stderr=(tmp_path / "sitl.log").open("w")) as process:  # fmt: skip
        wait_for_crtp(port, process, timeout_s=30)  # its port answers a scan probe
        yield f"udp://127.0.0.1:{port}", process


@contextmanager
def connected(uri: str, cache_dir):
    scf = SyncCrazyflie(uri, cf=Crazyflie(rw_cache=str(cache_dir)))
    t0 = time.monotonic()
    scf.open_link()
    try:
        scf.connect_s = time.monotonic() - t0
        scf.wait_for_params()
        scf.params_s = time.monotonic() - t0
        yield scf
    finally:
        scf.close_link()


def log_block(cf, names, period_ms=10, kind="float"):
    """A started LogConfig; returns (config, samples list of (ts, data))."""
    samples = []
    lc = LogConfig("test", period_in_ms=period_ms)
    for name in names:
        lc.add_variable(name, kind)
    lc.data_received_cb.add_callback(lambda ts, data, conf: samples.append((ts, data)))
    cf.log.add_config(lc)
    lc.start()
    return lc, samples


def read_from_vehicle(cf, name: str) -> str:
    """Ask the vehicle (not cflib's cache) for ``name``; its answer."""
    got = threading.Event()
    value = []

    def updated(complete_name, v):
        value.append(v)
        got.set()

    group, short = name.split(".")
    cf.param.add_update_callback(group=group, name=short, cb=updated)
    cf.param.request_param_update(name)
    assert got.wait(2.0), name
    cf.param.remove_update_callback(group=group, name=short, cb=updated)
    return value[-1]


def test_cflib_connects_sets_a_gain_and_streams_a_100_hz_log(tmp_path):
    with vehicle(tmp_path) as (uri, _), connected(uri, tmp_path) as scf:
        cf = scf.cf
        print(f"cflib open_link {scf.connect_s * 1e3:.0f} ms, "
              f"wait_for_params {scf.params_s * 1e3:.0f} ms")  # fmt: skip
        assert scf.connect_s < 2.0
        assert cf.param.get_value("pid_rate.roll_kp") == "250.0"
        cf.param.set_value("pid_rate.roll_kp", 180.0)
        assert read_from_vehicle(cf, "pid_rate.roll_kp") == "180.0"
        console = []
        cf.console.receivedChar.add_callback(console.append)
        cf.param.set_value("commander.enHighLevel", 1)
        assert read_from_vehicle(cf, "commander.enHighLevel") == "0"  # refused
        time.sleep(0.2)
        assert "commander.enHighLevel = 1: the emulator has no high-level" in "".join(
            console
        )
        names = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z",
                 "stabilizer.roll", "stabilizer.pitch", "stabilizer.yaw")  # fmt: skip
        lc, samples = log_block(cf, names)
        time.sleep(0.5)
        n0, t0 = len(samples), time.monotonic()
        time.sleep(3.0)
        rate = (len(samples) - n0) / (time.monotonic() - t0)
        lc.stop()
        print(f"log: {rate:.1f} samples/s of 6 floats (asked 100)")
        assert 90 <= rate <= 110
        stamps = [ts for ts, _ in samples[n0:]]
        steps = {b - a for a, b in zip(stamps, stamps[1:], strict=False)}
        assert steps <= {10, 20}, steps  # vehicle ms, 10 ms apart (20: one lost)
        assert samples[-1][1]["stateEstimate.z"] == 0.0


def test_second_connect_uses_the_toc_cache(tmp_path):
    with vehicle(tmp_path) as (uri, _):
        with connected(uri, tmp_path) as first:
            pass
        with connected(uri, tmp_path) as second:
            assert second.cf.param.get_value("stabilizer.controller") == "1"
    assert len(list(tmp_path.glob("*.json"))) == 2  # a log and a param TOC, two CRCs
    first_ms, second_ms = first.connect_s * 1e3, second.connect_s * 1e3
    print(f"connect {first_ms:.0f} ms, with the TOCs cached {second_ms:.0f} ms")


def test_setpoint_flight_climbs_then_the_watchdog_levels_out_and_locks(tmp_path):
    with vehicle(tmp_path, mavlink=False) as (uri, _), connected(uri, tmp_path) as scf:
        cf = scf.cf
        _, est = log_block(cf, ("stateEstimate.z", "stabilizer.roll",
                                "stabilizer.thrust"))  # fmt: skip
        _, motors = log_block(cf, ("motor.m1", "motor.m2"), kind="uint16_t")
        time.sleep(0.3)
        cf.commander.send_setpoint(0, 0, 0, 0)  # release the thrust lock
        for _ in range(150):  # 1.5 s at 100 Hz
            cf.commander.send_setpoint(4.0, 0, 0, CF21_HOVER_PLUS)
            time.sleep(0.01)
        t_stop = est[-1][0]
        z_stop = est[-1][1]["stateEstimate.z"]
        assert z_stop > 0.1, est[-1]  # climbed
        rolled = [d["stabilizer.roll"] for ts, d in est if t_stop - 300 < ts <= t_stop]
        assert min(rolled) > 2.0  # flying the commanded 4 deg
        time.sleep(2.6)
        after = {ts - t_stop: d for ts, d in est if ts > t_stop}
        level = [d for dt, d in after.items() if 1200 <= dt <= 1900]
        assert all(abs(d["stabilizer.roll"]) < 1.0 for d in level)  # levelled out
        assert all(d["stabilizer.thrust"] == CF21_HOVER_PLUS for d in level)  # kept
        locked = [d for dt, d in after.items() if dt >= 2100]
        assert locked and all(d["stabilizer.thrust"] == 0 for d in locked)
        assert motors[-1][1] == {"motor.m1": 0, "motor.m2": 0}
        for _ in range(30):  # locked until reboot
            cf.commander.send_setpoint(0, 0, 0, CF21_HOVER_PLUS)
            time.sleep(0.01)
        assert motors[-1][1] == {"motor.m1": 0, "motor.m2": 0}
