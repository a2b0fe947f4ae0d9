"""``offboard view``: bad input exits 2 with the field named, before anything starts."""

from __future__ import annotations

import pytest

from offboard.cli.main import main


def test_a_missing_file_is_bad_input(tmp_path, capsys):
    assert main(["view", str(tmp_path / "nope.rrd"), "--web"]) == 2
    assert f"no file {tmp_path / 'nope.rrd'}" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "named"),
    [(["--port", "0"], "--port: 0"), (["--grpc-port", "70000"], "--grpc-port: 70000"),
     (["--port", "9999", "--grpc-port", "9999"], "--grpc-port: 9999")],
)  # fmt: skip
def test_bad_ports_are_bad_input(tmp_path, capsys, args, named):
    path = tmp_path / "flight.rrd"
    path.write_bytes(b"")
    assert main(["view", str(path), "--web", *args]) == 2
    assert named in capsys.readouterr().err
