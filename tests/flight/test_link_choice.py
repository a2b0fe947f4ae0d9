"""The --connect URL picks the link (offboard.flight.link.link_choice), in one place."""

import pytest
from ports import free_udp_port

from offboard.cli.main import main as fly_main
from offboard.flight.config import FlyConfig
from offboard.flight.link import LinkKind
from offboard.flight.link.crtp_link import CrtpLink
from offboard.flight.link.link_choice import (
    check_crtp_config,
    count_up,
    link_kind,
    open_vehicle_link,
    parse_crtp_uri,
)
from offboard.flight.link.mocap_input import MocapInput
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_link import VehicleLink
from offboard.flight.position_source import PositionFixes, PositionSource
from offboard.flight.runner import Runner
from protocol.codec import Codec
from protocol.errors import ProtocolError
from protocol.link import UdpLink


@pytest.mark.parametrize(
    ("url", "kind"),
    [
        ("udpin:0.0.0.0:14540", LinkKind.MAVLINK),
        ("udpout:127.0.0.1:14540", LinkKind.MAVLINK),
        ("udp://127.0.0.1:19850", LinkKind.CRTP),
        ("udp://localhost:19851", LinkKind.CRTP),
        ("radio://0/80/2M/E7E7E7E7E7", LinkKind.CRTP),
        ("radio://0/80/250K", LinkKind.CRTP),
        ("radio://1/125/1M/E7E7E7E701?rate_limit=100", LinkKind.CRTP),
    ],
)
def test_the_scheme_picks_the_link(url, kind):
    assert link_kind(url) is kind


@pytest.mark.parametrize(
    ("url", "says"),
    [
        ("udp://127.0.0.1", "expected udpin:HOST:PORT"),  # cflib needs the port
        ("udp://127.0.0.1:0", "port 0"),
        ("udp://127.0.0.1:70000", "port 70000"),
        ("radio://0/126/2M", "channel 126"),
        ("radio://0/80/3M", "radio://DEV/CHANNEL/RATE"),
        ("radio://0/80/2M/XYZ", "radio://DEV/CHANNEL/RATE"),
        ("usb://0", "udp://HOST:PORT"),
        ("udp:127.0.0.1:14540", "legacy 'udp:' is ambiguous"),
        ("tcp://1.2.3.4:5", "radio://DEV/CHANNEL/RATE"),
    ],
)
def test_a_bad_url_names_every_form(url, says):
    with pytest.raises(ProtocolError) as raised:
        link_kind(url)
    assert says in str(raised.value)
    assert url in str(raised.value)


def test_a_base_url_counts_up_for_a_swarm():
    assert count_up("udp://127.0.0.1:19850", 3) == "udp://127.0.0.1:19853"
    assert count_up("udpin:0.0.0.0:14540", 2) == "udpin:0.0.0.0:14542"
    with pytest.raises(ProtocolError, match="one --connect URI per vehicle"):
        count_up("radio://0/80/2M/E7E7E7E7E7", 1)
    assert parse_crtp_uri("udp://h:1").port == 1


def test_open_vehicle_link_makes_the_link_of_the_url(tmp_path):
    positions = PositionFixes(PositionSource.AUTO)
    crtp = open_vehicle_link(
        FlyConfig(mission="table_4_2", connect="udp://127.0.0.1:19850",
                  tlog=tmp_path / "f.crtplog"), Rejections(), positions,
    )  # fmt: skip
    assert isinstance(crtp, CrtpLink) and crtp.kind is LinkKind.CRTP
    assert crtp.packet_log == tmp_path / "f.crtplog"
    crtp.close()  # never opened: nothing sent, the log closed
    mav = open_vehicle_link(
        FlyConfig(mission="table_4_2", connect="udpin:127.0.0.1:0"), Rejections(),
        positions,
    )  # fmt: skip
    assert isinstance(mav, VehicleLink) and mav.kind is LinkKind.MAVLINK
    mav.close()


@pytest.mark.parametrize(
    ("change", "says"),
    [
        ({"vehicle": "px4"}, "--vehicle px4 over CRTP"),
        ({"position": PositionSource.MOCAP}, "--position mocap over CRTP"),
        ({"signing_key": "key.hex"}, "--signing-key"),
    ],
)
def test_what_crtp_cannot_fly_is_refused_before_anything_is_sent(change, says):
    config = FlyConfig(mission="table_4_2", connect="udp://127.0.0.1:19850", **change)
    with pytest.raises(ValueError, match=says):
        check_crtp_config(config)
    with pytest.raises(ValueError, match=says):
        Runner(config)


def test_a_runner_over_crtp_says_so_and_has_no_udp_link():
    runner = Runner(FlyConfig(mission="table_4_2", connect="udp://127.0.0.1:19850"))
    try:
        assert runner.log.link == "crtp"
        assert runner.phases.takes_over is False
        with pytest.raises(TypeError, match="CRTP"):
            runner.link  # noqa: B018
    finally:
        runner.vehicle.close()


def test_mocap_over_crtp_is_its_own_socket_fused_and_forwarded():
    """``--mocap udpin:...``: a `MocapInput` forwarding to the link's extpos."""
    port = free_udp_port()
    config = FlyConfig(mission="table_4_2", connect="udp://127.0.0.1:19850",
                       position=PositionSource.MOCAP,
                       mocap=f"udpin:127.0.0.1:{port}")  # fmt: skip
    check_crtp_config(config)  # --position mocap is fine with --mocap
    runner = Runner(config)
    try:
        assert isinstance(runner.mocap, MocapInput)
        assert runner.mocap.link.local_address == ("127.0.0.1", port)
        assert runner.mocap.receive in runner.session.receivers
        assert runner.mocap._forward is runner.vehicle.extpos  # noqa: SLF001
    finally:
        runner.mocap.close()
        runner.vehicle.close()
    plain = Runner(FlyConfig(mission="table_4_2", connect="udp://127.0.0.1:19850"))
    assert plain.mocap is None  # without --mocap nothing changes
    plain.vehicle.close()


@pytest.mark.parametrize(
    ("change", "error", "says"),
    [
        ({"mocap": "udpin:127.0.0.1:14550"}, ValueError, "--mocap .* over MAVLink"),
        ({"connect": "udp://127.0.0.1:19850", "mocap": "udp://127.0.0.1:1"},
         ProtocolError, "--mocap 'udp://127.0.0.1:1'"),
    ],
)  # fmt: skip
def test_bad_mocap_input_is_refused_before_anything_is_sent(change, error, says):
    config = FlyConfig(**{"mission": "table_4_2", "connect": "udpin:127.0.0.1:0",
                          **change})  # fmt: skip
    with pytest.raises(error, match=says):
        Runner(config)


def test_a_mocap_port_in_use_is_bad_input_and_the_vehicle_link_is_closed():
    with UdpLink("udpin:127.0.0.1:0", Codec(1, 1)) as taken:
        port = taken.local_address[1]
        config = FlyConfig(mission="table_4_2", connect="udp://127.0.0.1:19850",
                           mocap=f"udpin:127.0.0.1:{port}")  # fmt: skip
        with pytest.raises(ProtocolError, match=str(port)):
            Runner(config)
    assert fly_main(["fly", "table_4_2", "--connect", "udp://127.0.0.1:19850",
                     "--mocap", "tcp:1"]) == 2  # fmt: skip
