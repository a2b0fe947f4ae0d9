r"""Fit a thrust map (command as a polynomial of total force) to a CSV table.

Reads (command, total_force_n) pairs
(``offboard.guidance.thrust_map_fit.read_thrust_table``:
``#`` lines are comments, ``# source: ...`` names the source), fits the
thesis' direction, ``u = c_n F^n + ... + c_0`` (eq. 3.11), by least squares
(``numpy.polynomial``) for degrees 1 and 2 (and ``--degree`` if other),
prints the coefficients, R^2, largest residual (counts) and largest force
error at the data's commands (mN) of each, and with ``--out`` writes the
map file of ``--degree`` for ``offboard``.

The command limits come from the profile (``cf1-2014``: the 2014 firmware
stops the motors at u <= 10000, so 10001; ``cf21``: the current firmware
stops them below 1000; both capped at 60000) or from ``--command-min``.

Usage::

    python tools/fit_thrust_map.py CSV [--out MAP.toml] [--profile NAME]
        [--degree 2] [--published=C2,C1,C0 [--published-label TEXT]]
        [--command-min U] [--note TEXT ...]

The shipped maps were made with (from the repository root)::

    python tools/fit_thrust_map.py offboard/guidance/thrust_maps/table_3_1.csv \
        --profile cf1-2014 --degree 2 --published=-209780,263090,2870 \
        --published-label "thesis eq. 3.11" \
        --out offboard/guidance/thrust_maps/cf1-2014.toml
    python tools/fit_thrust_map.py offboard/guidance/thrust_maps/forster_cf21.csv \
        --profile cf21 --degree 4 --out offboard/guidance/thrust_maps/cf21.toml \
        --note "..." (the note in its header)

Exit codes: 0 done, 2 bad input (the message names the file, line, value).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from offboard.guidance.thrust_map import ThrustMap, ThrustMapError, load_thrust_map
from offboard.guidance.thrust_map_fit import (
    PolynomialFit,
    ThrustTable,
    fit_command_polynomial,
    fit_thrust_map,
    read_thrust_table,
)
from protocol.thrust import LEGACY_THRUST_FULL

COMMAND_MIN_FLYING = {
    "cf1-2014": (10001, "FW-2014: a raw thrust <= 10000 stops the motors"),
    "cf21": (1000, "FW: a raw thrust < 1000 stops the motors"),
}
"""Lowest command that keeps the motors running, per profile, with its reason."""


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse the command line.

    Args:
        argv: Arguments without the program name (None: ``sys.argv[1:]``).

    Returns:
        The parsed arguments.
    """
    parser = argparse.ArgumentParser(
        prog="fit_thrust_map", description=__doc__.splitlines()[0]
    )
    parser.add_argument("csv", type=Path, help="(command, total_force_n) CSV file")
    parser.add_argument("--out", type=Path, help="write the map file (TOML) here")
    parser.add_argument(
        "--profile", help="vehicle profile name (default: the --out file's stem)"
    )
    parser.add_argument("--degree", type=int, default=2, help="degree of the map")
    parser.add_argument(
        "--published",
        type=_coefficients,
        help="published coefficients to compare, highest power first, "
        "comma-separated (write --published=-209780,263090,2870)",
    )
    parser.add_argument(
        "--published-label",
        default="published",
        help="what the published coefficients are, e.g. 'thesis eq. 3.11'",
    )
    parser.add_argument(
        "--command-min",
        type=int,
        help="lowest command that keeps the motors running, counts "
        f"(default: the profile's; known: {', '.join(COMMAND_MIN_FLYING)})",
    )
    parser.add_argument(
        "--note",
        action="append",
        default=[],
        help="a line for the map file's header (repeatable)",
    )
    return parser.parse_args(argv)


def polynomial_text(coefficients: Sequence[float], digits: int = 2) -> str:
    """``u = c2 F^2 + c1 F + c0`` for coefficients highest power first.

    Args:
        coefficients: Polynomial coefficients, highest power first.
        digits: Decimals printed.

    Returns:
        The formula as text.
    """
    n = len(coefficients) - 1
    terms = []
    for i, c in enumerate(coefficients):
        power = n - i
        factor = "" if power == 0 else " F" if power == 1 else f" F^{power}"
        sign = "-" if c < 0 else "+"
        terms.append((sign, f"{abs(c):.{digits}f}{factor}"))
    head = ("-" if terms[0][0] == "-" else "") + terms[0][1]
    return "u = " + " ".join([head] + [f"{s} {t}" for s, t in terms[1:]])


def fit_line(label: str, table: ThrustTable, coefficients: Sequence[float]) -> str:
    """One printed line: a formula, its R^2, residual and force error on the data.

    Args:
        label: What the coefficients are.
        table: The data.
        coefficients: u(F), highest power first.

    Returns:
        The line.
    """
    fit = evaluate(table, coefficients)
    return (
        f"{label}: {polynomial_text(coefficients)}   R^2 = {fit.r_squared:.6f}"
        f"   max |residual| = {fit.max_residual:.0f} counts"
        f"   max force error = {force_error(table, coefficients) * 1e3:.2f} mN"
    )


def evaluate(table: ThrustTable, coefficients: Sequence[float]) -> PolynomialFit:
    """R^2 and largest residual (counts) of coefficients on the table's data."""
    u = np.asarray(table.commands)
    residual = u - np.polyval(coefficients, np.asarray(table.forces_n))
    r_squared = 1.0 - float(residual @ residual) / float(((u - u.mean()) ** 2).sum())
    return PolynomialFit(tuple(coefficients), r_squared, float(abs(residual).max()))


def force_error(table: ThrustTable, coefficients: Sequence[float]) -> float:
    """Largest ``|F_i - F(u_i)|`` over the data, N.

    ``F(u_i)`` is the root of ``u(F) = u_i`` nearest the table's ``F_i``.
    """
    worst = 0.0
    for u, f in zip(table.commands, table.forces_n, strict=True):
        roots = np.roots([*coefficients[:-1], coefficients[-1] - u])
        worst = max(worst, float(np.min(np.abs(roots - f))))
    return worst


def report(
    table: ThrustTable,
    degree: int,
    published: Sequence[float] | None,
    label: str = "published",
) -> list[str]:
    """The printed summary: the data, the fits and the published comparison.

    Args:
        table: The data.
        degree: The map's degree (also reported if not 1 or 2).
        published: Coefficients to compare against, or None.
        label: What they are.

    Returns:
        The lines.
    """
    f, u = table.forces_n, table.commands
    lines = [
        f"data: {table.path}, {len(u)} points, force {min(f):g} ... {max(f):g} N, "
        f"command {min(u):g} ... {max(u):g} counts",
        f"source: {table.source}",
    ]
    for d in sorted({1, 2, degree}):
        fit = fit_command_polynomial(f, u, d)
        lines.append(fit_line(f"degree {d}", table, fit.coefficients))
    if published is not None:
        ours = fit_command_polynomial(f, u, len(published) - 1).coefficients
        change = ", ".join(
            f"{(c - p) / abs(p):+.1%}" for c, p in zip(ours, published, strict=True)
        )
        lines.append(fit_line(label, table, published))
        lines.append(f"degree {len(published) - 1} fit vs {label}: {change}")
    return lines


def map_text(thrust_map: ThrustMap, header: Sequence[str], reasons: str) -> str:
    """The map file: header comments, then the TOML keys.

    Args:
        thrust_map: The map to write.
        header: Comment lines (without ``#``) for the top of the file.
        reasons: Why the command limits are what they are.

    Returns:
        The file's text.
    """
    coefficients = ", ".join(repr(c) for c in thrust_map.coefficients)
    lines = [f"# {line}".rstrip() for line in header]
    lines += [
        "",
        f"profile = {_toml_string(thrust_map.profile)}",
        f"source = {_toml_string(thrust_map.source)}",
        f"degree = {thrust_map.degree}",
        "# u(F), highest power first: F total thrust in N, u command in counts",
        f"coefficients = [{coefficients}]",
        f"r_squared = {thrust_map.r_squared!r}",
        "",
        "[force_n]  # valid (fitted) total force range, N",
        f"min = {thrust_map.force_min_n!r}",
        f"max = {thrust_map.force_max_n!r}",
        "",
        f"[command]  # counts; {reasons}",
        f"min_flying = {thrust_map.command_min_flying}",
        f"max = {thrust_map.command_max}",
    ]
    return "\n".join(lines) + "\n"


def write_map(args: argparse.Namespace, table: ThrustTable, summary: list[str]) -> str:
    """Fit the map of ``args.degree``, write it to ``args.out`` and check it.

    Args:
        args: The parsed command line (``out`` set).
        table: The data.
        summary: The printed fit summary, recorded in the header.

    Returns:
        The line to print.

    Raises:
        ThrustMapError: If the profile's command limit is unknown or the fit
            is not increasing.
    """
    profile = args.profile or args.out.stem
    command_min, reason = _command_min(profile, args.command_min)
    thrust_map = fit_thrust_map(table, args.degree, profile, command_min)
    header = [
        f"Thrust map {profile}: legacy thrust command u (counts) as a polynomial",
        "of the total thrust F (N) of the vehicle, all four motors at the same u.",
        "Generated by tools/fit_thrust_map.py (least squares, numpy.polynomial);",
        "do not edit: regenerate from the repository root with",
        f"  {_command_line(args)}",
        "",
        *summary,
        "",
        f"This map: degree {args.degree}.",
        *args.note,
    ]
    args.out.write_text(
        map_text(thrust_map, header, f"{reason}; {LEGACY_THRUST_FULL} is the cap"),
        encoding="utf-8",
    )
    load_thrust_map(args.out)  # the file reads back
    return f"wrote {args.out} (profile {profile}, degree {args.degree})"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the tool.

    Args:
        argv: Arguments without the program name (None: ``sys.argv[1:]``).

    Returns:
        The exit code: 0 done, 2 bad input.
    """
    args = parse_args(argv)
    try:
        table = read_thrust_table(args.csv)
        if not 1 <= args.degree < len(table.commands):
            raise ThrustMapError(
                "--degree", args.degree, f"1 ... {len(table.commands) - 1}"
            )
        summary = report(table, args.degree, args.published, args.published_label)
        print("\n".join(summary))
        if args.out is not None:
            print(write_map(args, table, summary))
    except ThrustMapError as exc:
        print(f"fit_thrust_map: error: {exc}", file=sys.stderr)
        return 2
    return 0


def _coefficients(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(c) for c in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected comma-separated numbers"
        ) from None


def _command_min(profile: str, given: int | None) -> tuple[int, str]:
    if given is not None:
        return given, "lowest running command given on the command line"
    if profile not in COMMAND_MIN_FLYING:
        raise ThrustMapError(
            "--command-min",
            None,
            f"a value for profile {profile!r} (known: {', '.join(COMMAND_MIN_FLYING)})",
        )
    return COMMAND_MIN_FLYING[profile]


def _command_line(args: argparse.Namespace) -> str:
    words = ["python", "tools/fit_thrust_map.py", str(args.csv)]
    if args.profile:
        words += ["--profile", args.profile]
    words += ["--degree", str(args.degree)]
    if args.published is not None:
        words.append("--published=" + ",".join(f"{c:g}" for c in args.published))
        words += ["--published-label", args.published_label]
    if args.command_min is not None:
        words += ["--command-min", str(args.command_min)]
    words += ["--out", str(args.out)]
    for note in args.note:
        words += ["--note", note]
    return shlex.join(words)


def _toml_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


if __name__ == "__main__":
    sys.exit(main())
