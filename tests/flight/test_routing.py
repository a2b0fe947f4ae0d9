"""The runner flies the SITL through a standard MAVLink router (MAVProxy).

    sitl --link udpout:127.0.0.1:M  ->  mavproxy.py --master=udpin:127.0.0.1:M
                                          --out=udpout:127.0.0.1:R
    offboard runner on udpin:127.0.0.1:R

MAVProxy runs with its default modules, so it behaves as a ground station
too (its own heartbeats as system 255, the parameter download, mission and
fence requests); the flight must not mind.
"""

import re
import shutil
import subprocess

import pytest
from fly_harness import SPEED
from ports import free_udp_port

from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner

pytestmark = [pytest.mark.flight, pytest.mark.timeout(90)]


def test_runner_flies_the_sitl_through_mavproxy(tmp_path):
    """Take-off, mission, landing through the router; MAVProxy sees it all."""
    mavproxy = shutil.which("mavproxy.py")
    assert mavproxy, "MAVProxy is a test dependency: pip install -e '.[test]'"
    master = free_udp_port()
    log: list[str] = []
    runner = Runner(FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0",
                              connect_timeout_s=20.0), progress=log.append)  # fmt: skip
    out = runner.link.local_address[1]
    router_log = (tmp_path / "mavproxy.log").open("w+")
    sitl_log = (tmp_path / "sitl.log").open("w+")
    router = subprocess.Popen(
        [mavproxy, f"--master=udpin:127.0.0.1:{master}",
         f"--out=udpout:127.0.0.1:{out}", "--daemon", "--non-interactive",
         "--no-state", "--streamrate=-1"],
        stdin=subprocess.DEVNULL, stdout=router_log, stderr=subprocess.STDOUT,
        cwd=tmp_path,
    )  # fmt: skip
    start = runner.mission.start_position
    sitl = start_sitl([f"udpout:127.0.0.1:{master}"], [(start[0], start[1], 0.0)],
                      stderr=sitl_log, stdout=None, profile=DEMO_PROFILE,
                      speed=SPEED, seed=1)  # fmt: skip
    try:
        summary = runner.run().to_json()
        peers = set(runner.link.stats().peers)
    finally:
        runner.link.close()
        stop_sitl(sitl)
        stop_sitl(router)
    router_log.seek(0)
    routed = router_log.read()
    sitl_log.seek(0)
    vehicle = sitl_log.read()
    router_log.close()
    sitl_log.close()
    assert summary["outcome"] == "completed", (summary["reason"], routed[-2000:])
    assert summary["final_error_m"] < 0.05
    assert summary["tracking_max_m"] < 0.3
    assert (1, 1) in peers  # the vehicle, heard through the router only
    assert "Detected vehicle 1:1" in routed
    assert re.search(r"Received \d+ parameters", routed)  # its GCS side worked
    assert "ARMED" in routed and "DISARMED" in routed  # it saw our commands
    assert "mode OFFBOARD" in vehicle and "disarmed" in vehicle
