"""The demo's summary files: ``summary.json`` and ``summary.txt``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Protocol


class Summary(Protocol):
    """A flight's or a swarm's summary (`FlightSummary`, `SwarmSummary`)."""

    def to_json(self) -> dict[str, object]:
        """The summary as JSON-ready values."""
        ...

    def text_lines(self) -> list[str]:
        """The summary as aligned ``key value`` lines."""
        ...


def write_summary(out: Path, summary: Summary) -> list[Path]:
    """Write ``summary.txt`` and ``summary.json`` into ``out``; their paths."""
    json_path, text_path = out / "summary.json", out / "summary.txt"
    json_path.write_text(json.dumps(summary.to_json(), indent=2, default=str) + "\n")
    text_path.write_text("\n".join(summary.text_lines()) + "\n")
    return [text_path, json_path]
