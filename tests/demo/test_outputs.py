"""The demo's summary files: ``summary.json`` and ``summary.txt``."""

import json
import math

from offboard.demo.outputs import write_summary
from offboard.flight.outcome import Outcome
from offboard.flight.summary import FlightLog


def test_both_files_hold_the_summary(tmp_path):
    log = FlightLog("table_4_2", "cf1-2014")
    log.reason = "no telemetry for 0.512 s"
    summary = log.summary(Outcome.TELEMETRY_LOST, rejected={"input": {"a:B": 2}})
    written = write_summary(tmp_path, summary)
    assert written == [tmp_path / "summary.txt", tmp_path / "summary.json"]
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert list(doc) == list(summary.to_json())
    assert doc["outcome"] == "telemetry_lost"
    assert doc["reason"] == "no telemetry for 0.512 s"
    assert math.isnan(doc["flight_time_s"])  # never armed: NaN, as Python writes it
    assert doc["rejected"] == {"input": {"a:B": 2}}
    text = (tmp_path / "summary.txt").read_text()
    assert text == "\n".join(summary.text_lines()) + "\n"
    assert text.startswith("outcome          telemetry_lost\n")


def test_values_json_cannot_hold_are_written_as_text(tmp_path):
    class Odd:
        def __str__(self) -> str:
            return "odd value"

    class Summary:
        def to_json(self):
            return {"path": tmp_path / "f.rrd", "odd": Odd()}

        def text_lines(self):
            return ["path  f.rrd"]

    write_summary(tmp_path, Summary())
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert doc == {"path": str(tmp_path / "f.rrd"), "odd": "odd value"}
    assert (tmp_path / "summary.txt").read_text() == "path  f.rrd\n"
