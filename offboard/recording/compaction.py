"""Compacting a closed recording: few large chunks instead of one per batch.

While a flight is recorded, the writer sends every entity's ticks in
batches (one chunk each, every 0.25 s), so that a killed writer loses
little; the file then holds about 25 times the chunks it needs. When the
recorder closes, `compact_recording` reads the file back, merges the
chunks with rerun's optimizer (`rerun.chunk.OptimizationProfile.OBJECT_STORE`,
the profile ``rerun rrd stats`` measures against), and writes it again
with the final blueprint, under the same application and recording id,
to a temporary file that then replaces the original in one rename. A
crash before the rename leaves the uncompacted file as it was.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import OptimizationProfile, RrdReader


@dataclass(frozen=True)
class Compaction:
    """Chunks (of the recording store) and bytes before and after compaction."""

    chunks_before: int
    chunks_after: int
    bytes_before: int
    bytes_after: int


def temporary_path(path: Path) -> Path:
    """Where the compacted file is written before it replaces ``path``."""
    return path.with_name(path.name + ".compacting")


def compact_recording(path: str | Path, blueprint: rrb.Blueprint) -> Compaction:
    """Rewrite a closed ``.rrd`` with its chunks merged and ``blueprint`` stored.

    Args:
        path: a recording whose writer has closed it (it has its footer).
        blueprint: the layout to store (made active and default).

    Returns:
        The chunk counts and sizes before and after.

    Raises:
        ValueError: the file holds no recording.
    """
    path = Path(path)
    reader = RrdReader(path)
    recordings = reader.recordings()
    if not recordings:
        raise ValueError(f"{path}: no recording in the file")
    entry = recordings[0]
    before = _count_chunks(reader, entry)
    store = reader.stream(store=entry).collect(
        optimize=OptimizationProfile.OBJECT_STORE
    )
    tmp = temporary_path(path)
    rec = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id)
    try:
        rec.set_sinks(rr.FileSink(str(tmp)))
        rec.send_blueprint(blueprint, make_active=True, make_default=True)
        rec.send_chunks(store)
        rec.flush()
    finally:
        rec.disconnect()
    size_before = path.stat().st_size
    os.replace(tmp, path)
    written = RrdReader(path)
    after = _count_chunks(written, written.recordings()[0])
    return Compaction(before, after, size_before, path.stat().st_size)


def _count_chunks(reader: RrdReader, entry: object) -> int:
    """Chunks of one store of a file."""
    return sum(1 for _ in reader.stream(store=entry))  # type: ignore[arg-type]


def compact_or_keep(path: Path, blueprint: rrb.Blueprint) -> Compaction | None:
    """`compact_recording`, or (on any failure) a warning and the file as it was."""
    try:
        return compact_recording(path, blueprint)
    except Exception as exc:  # noqa: BLE001 - the uncompacted file is still good
        temporary_path(path).unlink(missing_ok=True)
        warnings.warn(
            f"flight recorder: not compacted: {exc}", RuntimeWarning, stacklevel=2
        )
        return None
