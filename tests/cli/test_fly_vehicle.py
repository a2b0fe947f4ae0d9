"""``offboard fly --vehicle``: a mission that does not fit the vehicle is bad input.

In process (`offboard.cli.main.main`, output captured), against a socket
of this test that would see anything the runner sent.
"""

import contextlib
import io
import json
import socket

from offboard.cli.main import main


def fly(*args: str) -> tuple[int, str, str, bytes | None]:
    """``offboard fly ARGS --connect udpout:...``: code, stdout, stderr, a datagram."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle:
        vehicle.bind(("127.0.0.1", 0))
        vehicle.settimeout(0.1)
        url = f"udpout:127.0.0.1:{vehicle.getsockname()[1]}"
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["fly", *args, "--connect", url])
        try:
            sent = vehicle.recv(4096)
        except TimeoutError:
            sent = None
    return code, out.getvalue(), err.getvalue(), sent


def test_a_thesis_mission_on_the_cf21_is_refused_before_anything_is_sent():
    code, out, err, sent = fly("table_4_2", "--profile", "cf21")
    assert code == 2 and out == "" and sent is None
    assert "table_4_2.toml: [vehicle].mass = 0.019: expected the mass of" in err
    assert "cf21" in err and "mass_kg = 0.029 kg" in err


def test_vehicle_overrides_profile_and_json_says_bad_input():
    code, out, _, sent = fly("table_4_2", "--profile", "cf1-2014", "--vehicle",
                             "cf21", "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == 2 and sent is None and doc["status"] == "bad_input"
    assert "0.019" in doc["diagnosis"]["message"]
    assert "0.029" in doc["diagnosis"]["message"]


def test_an_unknown_vehicle_lists_what_is_known():
    code, _, err, sent = fly("table_4_2", "--vehicle", "cf3")
    assert code == 2 and sent is None
    assert "vehicle = 'cf3': expected a vehicle file or a shipped vehicle: " in err
    assert "cf1-2014, cf21, cf21-ideal, or px4" in err
