"""The summary panel of a recording: the numbers a user asks first, rounded.

Markdown for ``/metadata/summary`` from the flight summary (the JSON of
`FlightRecorder.log_outcome`) and the planner's facts (``metadata
["planner"]`` of `FlightRecorder.log_mission`): outcome, tracking RMS and
max, fuel planned and used, planner time, the losslessness gap. Missing
or non-finite numbers print as a dash.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

KEY = "planned: wide blue band; flown (estimate): thin orange; vehicle's own: purple"
"""The colour key of the plots and the 3D view (their legends are hidden)."""


def _number(value: object, scale: float = 1.0, digits: int = 1) -> str:
    """``value * scale`` rounded to ``digits``, or a dash."""
    try:
        x = float(value) * scale  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "-"
    return f"{x:.{digits}f}" if math.isfinite(x) else "-"


def _gap(value: object) -> str:
    """A losslessness gap (m/s^2) in two significant digits, or a dash."""
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return "-"
    return f"{x:.2g} m/s^2" if math.isfinite(x) else "-"


def segments_line(segments: Sequence[Mapping[str, object]]) -> str:
    """The segments' start and end on the vehicle clock, s, to 0.01 s."""
    parts = [
        f"{s.get('name')} {_number(s.get('start_s'), digits=2)}-"
        f"{_number(s.get('end_s'), digits=2)}"
        for s in segments
    ]
    return "- segments (vehicle s): " + ", ".join(parts)


def summary_markdown(
    name: str,
    outcome: Mapping[str, object],
    planner: Mapping[str, object] | None,
    segments: Sequence[Mapping[str, object]] = (),
) -> str:
    """The summary panel's Markdown.

    Args:
        name: the mission's name.
        outcome: the flight summary (``tracking_rms_m``, ``fuel_used``, ...).
        planner: the planner's facts (``total_ms``, ``lossless_gap``, ...),
            or None.
        segments: the flight plan's segment table (``name``, ``start_s``,
            ``end_s``, vehicle s); the full-precision table stays in
            ``/metadata/segments``.

    Returns:
        A heading with the outcome, then one line per number, with units.
    """
    planner = planner or {}
    reason = str(outcome.get("reason") or "")
    head = f"**{name}: {outcome.get('outcome', '-')}**" + (
        f" ({reason})" if reason else ""
    )
    lines = [
        head,
        "",
        f"- tracking (mission) RMS {_number(outcome.get('tracking_rms_m'), 1e3)} mm, "
        f"max {_number(outcome.get('tracking_max_m'), 1e3)} mm",
        f"- fuel planned {_number(outcome.get('fuel_planned'))} m/s, "
        f"used {_number(outcome.get('fuel_used'))} m/s",
        f"- planner {_number(planner.get('total_ms'), digits=0)} ms "
        f"({planner.get('backend', '-')}, {planner.get('status', '-')}), "
        f"losslessness gap {_gap(planner.get('lossless_gap'))}",
        f"- flight {_number(outcome.get('flight_time_s'))} s, final error "
        f"{_number(outcome.get('final_error_m'), 1e3)} mm",
        *([segments_line(segments)] if segments else []),
        "",
        f"_{KEY}_",
    ]
    return "\n".join(lines)
