"""Thrust-map fitting: measured (command, force) tables to a `ThrustMap`, offline.

The library side of ``tools/fit_thrust_map.py``: read a CSV table of
(legacy thrust command in counts, total thrust in N) pairs
(`read_thrust_table`), fit the command as a polynomial of the force by
least squares (`fit_command_polynomial`, thesis eq. 3.11) and make the
runtime map of it (`fit_thrust_map`). The guidance loop never imports this
module; it loads the map files the tool writes
(`offboard.guidance.thrust_map.load_thrust_map`).

CSV format::

    # source: THESIS Table 3.1 ...     (``# source:`` lines name the source)
    command,total_force_n              (optional header row)
    10001,0.028
    15000,0.048

Rows must increase in both command and force. Every error names the file
and line, the column, the value and what was expected, e.g.
``t.csv:3: total_force_n = 'abc': expected a number (N)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.polynomial import Polynomial

from offboard.guidance.thrust_map import ThrustMap, ThrustMapError
from protocol.thrust import LEGACY_THRUST_FULL, LEGACY_THRUST_WIRE_MAX

_HEADER = ("command", "total_force_n")
"""The optional CSV header row."""


@dataclass(frozen=True)
class ThrustTable:
    """Measured (command, total force) pairs, from a CSV file.

    Attributes:
        commands: legacy thrust commands, counts, increasing.
        forces_n: total thrust at each command, N, increasing.
        source: the text of the file's ``# source:`` lines (else its name).
        path: the file read.
    """

    commands: tuple[float, ...]
    forces_n: tuple[float, ...]
    source: str
    path: str


@dataclass(frozen=True)
class PolynomialFit:
    """A least-squares fit of command as a polynomial of force.

    Attributes:
        coefficients: ``u(F)``, highest power first (F in N, u in counts).
        r_squared: ``1 - SS_res / SS_tot`` of u.
        max_residual: largest ``|u - u(F)|`` over the data, counts.
    """

    coefficients: tuple[float, ...]
    r_squared: float
    max_residual: float


def read_thrust_table(path: str | Path) -> ThrustTable:
    """Read a (command, total_force_n) CSV file.

    Lines starting with ``#`` are comments (``# source: ...`` lines give the
    source); an optional ``command,total_force_n`` header row may come
    first. Rows must increase in both command and force.

    Args:
        path: The CSV file.

    Returns:
        The table.

    Raises:
        ThrustMapError: Naming the file, line and value, if a row is bad or
            there are fewer than 3 rows.
    """
    path = str(path)
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ThrustMapError(
            "(file)", str(exc), "a readable UTF-8 file", path
        ) from None
    rows: list[tuple[float, float]] = []
    sources: list[str] = []
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if text.startswith("#"):
            if text[1:].strip().lower().startswith("source:"):
                sources.append(text[1:].strip()[len("source:") :].strip())
            continue
        fields = tuple(field.strip() for field in text.split(","))
        if not text or (not rows and fields == _HEADER):
            continue
        try:
            rows.append(_row(fields, rows[-1] if rows else None))
        except ThrustMapError as exc:
            raise exc.with_source(f"{path}:{number}") from None
    if len(rows) < 3:
        raise ThrustMapError("(rows)", len(rows), "at least 3 data rows", path)
    commands, forces = zip(*rows, strict=True)
    return ThrustTable(commands, forces, " ".join(sources) or Path(path).name, path)


def fit_command_polynomial(
    forces_n: Sequence[float], commands: Sequence[float], degree: int
) -> PolynomialFit:
    """Least-squares fit of command as a polynomial of force (thesis eq. 3.11).

    Args:
        forces_n: Total forces, N.
        commands: Commands at those forces, counts.
        degree: Polynomial degree, >= 1 and < the number of points.

    Returns:
        The fit (``numpy.polynomial.Polynomial.fit``, in the unscaled F).

    Raises:
        ValueError: If the degree is not in [1, number of points - 1].
    """
    f, u = np.asarray(forces_n, float), np.asarray(commands, float)
    if not 1 <= degree < len(f):
        raise ValueError(f"degree {degree}: expected 1 ... {len(f) - 1}")
    poly = Polynomial.fit(f, u, degree).convert()
    coefficients = np.zeros(degree + 1)
    coefficients[: len(poly.coef)] = poly.coef
    residual = u - poly(f)
    r_squared = 1.0 - float(residual @ residual) / float(((u - u.mean()) ** 2).sum())
    return PolynomialFit(
        tuple(float(c) for c in coefficients[::-1]),
        r_squared,
        float(np.abs(residual).max()),
    )


def fit_thrust_map(
    table: ThrustTable,
    degree: int,
    profile: str,
    command_min_flying: int,
    command_max: int = LEGACY_THRUST_FULL,
) -> ThrustMap:
    """Fit a thrust map of the given degree to a table.

    Args:
        table: The measured pairs.
        degree: Polynomial degree of u(F).
        profile: Vehicle profile name.
        command_min_flying: Lowest command that keeps the motors running.
        command_max: Command cap, counts.

    Returns:
        The map, valid over the table's force range.

    Raises:
        ThrustMapError: If the fit is not increasing over the range.
    """
    fit = fit_command_polynomial(table.forces_n, table.commands, degree)
    return ThrustMap(
        profile=profile,
        source=table.source,
        coefficients=fit.coefficients,
        force_min_n=min(table.forces_n),
        force_max_n=max(table.forces_n),
        command_min_flying=command_min_flying,
        command_max=command_max,
        r_squared=fit.r_squared,
    )


def _row(
    fields: tuple[str, ...], previous: tuple[float, float] | None
) -> tuple[float, float]:
    """One CSV data row, checked against the row before it."""
    if len(fields) != 2:
        raise ThrustMapError(
            "row", ",".join(fields), "2 comma-separated numbers: command, total_force_n"
        )
    command = _csv_number(fields[0], "command", "counts")
    force = _csv_number(fields[1], "total_force_n", "N")
    if not 0.0 <= command <= LEGACY_THRUST_WIRE_MAX:
        raise ThrustMapError(
            "command", fields[0], f"a command in [0, {LEGACY_THRUST_WIRE_MAX}] counts"
        )
    if force < 0.0:
        raise ThrustMapError("total_force_n", fields[1], "a force >= 0 N")
    if previous is not None and command <= previous[0]:
        raise ThrustMapError(
            "command", fields[0], f"more than the previous row's {previous[0]:g}"
        )
    if previous is not None and force <= previous[1]:
        raise ThrustMapError(
            "total_force_n", fields[1], f"more than the previous row's {previous[1]:g}"
        )
    return command, force


def _csv_number(text: str, key: str, unit: str) -> float:
    """A finite number from a CSV field, in ``unit`` (for the message)."""
    try:
        value = float(text)
    except ValueError:
        raise ThrustMapError(key, text, f"a number ({unit})") from None
    if not math.isfinite(value):
        raise ThrustMapError(key, text, f"a finite number ({unit})")
    return value
