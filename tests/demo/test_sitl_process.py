"""The one SITL helper: the command lines it builds mean what they say to ``sitl``.

Each command line is parsed by the real ``sitl`` argument parser (in this
process) into the configuration the emulator would run; one ``flight``
test starts a SITL and stops it.
"""

import subprocess
import sys

import pytest

from offboard.demo.sitl_process import (
    DEMO_PROFILE,
    running_sitl,
    sitl_command,
    stop_sitl,
)
from sitl.cli import build_parser, config_from_args
from sitl.fleet_cli import fleet_config_from_args


def parsed(cmd: list[str]):
    assert cmd[:3] == [sys.executable, "-m", "sitl"]
    return build_parser().parse_args(cmd[3:])


def test_one_vehicle_on_its_link():
    cmd = sitl_command(["udpout:127.0.0.1:14550"], [(-1.0, -1.0, 0.0)], speed=3.0)
    config = config_from_args(parsed(cmd))
    assert config.link == "udpout:127.0.0.1:14550"
    assert config.start_world == (-1.0, -1.0, 0.0)
    assert config.profile == DEMO_PROFILE == "cf1-2014"
    assert config.speed == 3.0 and config.seed == 1
    assert "--vehicles" not in cmd


def test_numbers_are_written_short_and_exact():
    cmd = sitl_command(["udpin:0.0.0.0:5"], [(0.25, -1, 1e-3)], speed=2)
    i = cmd.index("--start")
    assert cmd[i + 1 : i + 4] == ["0.25", "-1", "0.001"]
    assert cmd[cmd.index("--speed") + 1] == "2"


def test_a_fleet_gets_a_link_and_a_start_each():
    links = [f"udpout:127.0.0.1:{14540 + k}" for k in range(3)]
    starts = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.5, 0.0)]
    cmd = sitl_command(links, starts, profile="cf21", seed=None)
    config = fleet_config_from_args(parsed(cmd))
    assert [v.link for v in config.vehicles] == links
    assert [v.start_world for v in config.vehicles] == starts
    assert [v.system_id for v in config.vehicles] == [1, 2, 3]
    assert {v.profile for v in config.vehicles} == {"cf21"}
    assert not config.one_link and config.seed is None
    assert "--seed" not in cmd


def test_one_link_puts_the_whole_fleet_on_one_socket():
    starts = [(0, 0, 0), (0.1, 0, 0), (2, 0, 0)]
    cmd = sitl_command(["udpout:127.0.0.1:9000"], starts, one_link=True,
                       extra=["--contact-radius", "0.15"])  # fmt: skip
    config = fleet_config_from_args(parsed(cmd))
    assert config.one_link
    assert [v.link for v in config.vehicles] == ["udpout:127.0.0.1:9000"] * 3
    assert [v.start_world for v in config.vehicles] == [
        (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (2.0, 0.0, 0.0)
    ]  # fmt: skip
    assert config.contact_radius_m == 0.15


def test_extra_flags_come_last_as_given():
    extra = ["--tlog", "/tmp/x.tlog", "--outage", "1.0:4.0"]
    cmd = sitl_command(["udpout:127.0.0.1:1"], [(0, 0, 0)], extra=extra)
    assert cmd[-4:] == extra
    args = parsed(cmd)
    assert str(args.tlog) == "/tmp/x.tlog" and args.outage == [(1.0, 4.0)]


@pytest.mark.parametrize(
    ("links", "starts", "one_link", "message"),
    [
        (["udpout:127.0.0.1:1"] * 2, [(0, 0, 0)], False, "2 links for 1 start"),
        (["udpout:127.0.0.1:1"], [(0, 0, 0)] * 2, False, "1 links for 2 start"),
        (["udpout:127.0.0.1:1"] * 2, [(0, 0, 0)] * 2, True, "expected one"),
    ],
)
def test_links_and_starts_must_match(links, starts, one_link, message):
    with pytest.raises(ValueError, match=message):
        sitl_command(links, starts, one_link=one_link)


@pytest.mark.flight
def test_running_sitl_is_stopped_cleanly_whatever_happens():
    """SIGTERM at the end of the block (exit 0); stopping it again is harmless."""
    with pytest.raises(RuntimeError, match="in the block"):
        with running_sitl(["udpout:127.0.0.1:9"], [(0, 0, 0)], speed=5.0,
                          stderr=subprocess.PIPE) as sitl:  # fmt: skip
            line = sitl.stderr.readline().decode()
            assert "cf1-2014 on udpout:127.0.0.1:9 at 5x" in line
            raise RuntimeError("in the block")
    assert sitl.returncode == 0  # it ran until SIGTERM and exited cleanly
    stop_sitl(sitl)
    assert sitl.returncode == 0
    sitl.stderr.close()
