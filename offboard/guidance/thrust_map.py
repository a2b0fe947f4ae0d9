"""Thrust maps: total thrust in N to the Crazyflie legacy thrust command, and back.

A map is the thesis' kind of fit (eq. 3.11): the legacy thrust command
``u`` (counts, the RPYT packet's thrust field) as a polynomial of the total
thrust ``F`` of the vehicle (N, all four motors at the same ``u``)::

    u(F) = c_n F^n + ... + c_1 F + c_0      (coefficients highest power first)

fitted by least squares to measured (command, total force) pairs
(``tools/fit_thrust_map.py``, with `offboard.guidance.thrust_map_fit`).
The shipped maps are in ``offboard/guidance/thrust_maps/``: ``cf1-2014``
(thesis Table 3.1, degree 2) and ``cf21`` (Förster's CF2.0 per-motor
quadratic, times 4, degree 4). This module is what the guidance loop uses:
the map, its loader and the shipped maps by name.

**Rules outside the fitted data** (``[force_min_n, force_max_n]``, the
range of the data the map was fitted to; `ThrustMap.command_from_force`):

- ``F <= 0`` gives ``u = 0``, motors off. It is the only way to get 0.
- Outside the fitted range the map continues along its tangent at the
  nearer end of the range (linear extrapolation; it stays increasing).
- The command is then clipped to ``[command_min_flying, command_max]``:
  any ``F > 0`` gets at least the lowest command that keeps the motors
  running (so a requested force below what a running vehicle gives is
  exceeded rather than cut to 0), and at most 60000, the firmware cap.

`ThrustMap.force_from_command` is the inverse of that rule on the
increasing branch. Normalized thrust follows `protocol.thrust`:
``thrust = u / 60000``.

Map file format (TOML, written by ``tools/fit_thrust_map.py``)::

    profile = "cf1-2014"
    source = "THESIS Table 3.1 ..."
    degree = 2
    coefficients = [-214458.3, 264622.3, 2771.1]   # u(F), highest power first
    r_squared = 0.99994
    [force_n]
    min = 0.028                 # valid (fitted) total force range, N
    max = 0.279
    [command]
    min_flying = 10001          # lowest command that keeps the motors running
    max = 60000                 # cap (normalized thrust 1)

Every error names the file, the key, the value and what was expected, e.g.
``cf21.toml: [force_n].min = -1.0: expected a number >= 0 N``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial

from offboard.errors import InputError
from offboard.shipped import find_file, shipped_names
from protocol.config_file import TableReader, read_toml
from protocol.thrust import LEGACY_THRUST_FULL

_KEYS: dict[str, tuple[str, ...]] = {
    "": ("profile", "source", "degree", "coefficients", "r_squared")
    + ("force_n", "command"),
    "force_n": ("min", "max"),
    "command": ("min_flying", "max"),
}


class ThrustMapError(InputError):
    """A thrust map or thrust table value is missing, mistyped or out of range."""


@dataclass(frozen=True)
class ThrustMap:
    """Total thrust (N) to legacy thrust command (counts) of one vehicle.

    Attributes:
        profile: vehicle profile name, e.g. ``"cf21"``.
        source: where the fitted data came from.
        coefficients: ``u(F)`` polynomial, highest power first; F total
            thrust in N, u in counts. Increasing over the force range.
        force_min_n: lowest total force of the fitted data, N.
        force_max_n: highest total force of the fitted data, N.
        command_min_flying: lowest command that keeps the motors running,
            counts (cf1-2014: 10001, cf21: 1000).
        command_max: highest command, counts (60000, the firmware cap).
        r_squared: coefficient of determination of the fit (of u), or NaN.
    """

    profile: str
    source: str
    coefficients: tuple[float, ...]
    force_min_n: float
    force_max_n: float
    command_min_flying: int
    command_max: int = LEGACY_THRUST_FULL
    r_squared: float = math.nan

    def __post_init__(self) -> None:
        coefficients = tuple(float(c) for c in self.coefficients)
        object.__setattr__(self, "coefficients", coefficients)
        if not coefficients or not all(math.isfinite(c) for c in coefficients):
            raise ThrustMapError("coefficients", coefficients, "finite numbers")
        if not 0.0 <= self.force_min_n < self.force_max_n < math.inf:
            raise ThrustMapError(
                "[force_n]",
                [self.force_min_n, self.force_max_n],
                "0 <= min < max, finite, N",
            )
        if not 1 <= self.command_min_flying < self.command_max <= LEGACY_THRUST_FULL:
            raise ThrustMapError(
                "[command]",
                [self.command_min_flying, self.command_max],
                f"1 <= min_flying < max <= {LEGACY_THRUST_FULL} counts",
            )
        if not _increasing(coefficients, self.force_min_n, self.force_max_n):
            raise ThrustMapError(
                "coefficients",
                list(coefficients),
                f"u(F) increasing over [{self.force_min_n}, {self.force_max_n}] N",
            )

    @property
    def degree(self) -> int:
        """Degree of the polynomial u(F)."""
        return len(self.coefficients) - 1

    def command_from_force(self, force_n: float) -> float:
        """Legacy thrust command for a total thrust.

        Args:
            force_n: Total thrust of the vehicle, N.

        Returns:
            The command u, counts: 0 if ``force_n <= 0`` (motors off);
            otherwise u(F) (tangent-extrapolated outside the fitted force
            range) clipped to ``[command_min_flying, command_max]``.

        Raises:
            ValueError: If ``force_n`` is NaN.
        """
        force_n = _not_nan(force_n, "force_n")
        if force_n <= 0.0:
            return 0.0
        u = self._extended_command(force_n)
        return min(max(u, float(self.command_min_flying)), float(self.command_max))

    def force_from_command(self, command: float) -> float:
        """Total thrust at a legacy thrust command (the inverse map).

        Inside the fitted range this is the root of ``u(F) = command`` on the
        increasing branch, the only one in ``[force_min_n, force_max_n]``
        (for the thesis' quadratic, whose vertex is at 0.62 N above the
        range, the smaller root), found by bisection to 1 ulp. Outside it,
        the inverse of the tangent extrapolation.

        Args:
            command: Legacy thrust command u, counts.

        Returns:
            Total thrust, N, >= 0: 0 below ``command_min_flying`` (motors
            off); commands above ``command_max`` count as ``command_max``.

        Raises:
            ValueError: If ``command`` is NaN.
        """
        u = _not_nan(command, "command")
        if u < self.command_min_flying:
            return 0.0
        u = min(u, float(self.command_max))
        lo, hi = self.force_min_n, self.force_max_n
        u_lo, u_hi = self._poly(lo), self._poly(hi)
        if u < u_lo:
            return max(lo + (u - u_lo) / self._slope(lo), 0.0)
        if u > u_hi:
            return hi + (u - u_hi) / self._slope(hi)
        return _bisect(self._poly, u, lo, hi)

    def normalized_from_force(self, force_n: float) -> float:
        """Normalized collective thrust for a total thrust (`protocol.thrust`).

        Args:
            force_n: Total thrust of the vehicle, N.

        Returns:
            ``command_from_force(force_n) / 60000``, dimensionless in [0, 1];
            the vehicle's ``legacy_thrust_from_normalized`` gives back the
            rounded command.

        Raises:
            ValueError: If ``force_n`` is NaN.
        """
        return self.command_from_force(force_n) / LEGACY_THRUST_FULL

    def scaled(self, factor: float) -> ThrustMap:
        """The map of a vehicle whose forces are ``factor`` times this one's.

        The new map gives at every command ``factor`` times this map's force:
        ``u'(F) = u(F / factor)``, so coefficient ``c_k`` becomes
        ``c_k / factor^k`` and the force range scales by ``factor``.

        Args:
            factor: Force ratio, > 0 (e.g. 1.05 for a 5 % stronger vehicle).

        Returns:
            The scaled map (same profile and command limits).

        Raises:
            ValueError: If ``factor`` is not a finite number > 0.
        """
        if not (math.isfinite(factor) and factor > 0.0):
            raise ThrustMapError("factor", factor, "a finite number > 0")
        n = self.degree
        return ThrustMap(
            profile=self.profile,
            source=f"{self.source}; forces scaled by {factor!r}",
            coefficients=tuple(
                c / factor ** (n - i) for i, c in enumerate(self.coefficients)
            ),
            force_min_n=self.force_min_n * factor,
            force_max_n=self.force_max_n * factor,
            command_min_flying=self.command_min_flying,
            command_max=self.command_max,
            r_squared=self.r_squared,
        )

    def _poly(self, force_n: float) -> float:
        return _horner(self.coefficients, force_n)

    def _slope(self, force_n: float) -> float:
        n = self.degree
        derivative = [c * (n - i) for i, c in enumerate(self.coefficients[:-1])]
        return _horner(derivative, force_n)

    def _extended_command(self, force_n: float) -> float:
        """u(F) inside the fitted range, its tangent line outside it."""
        end = min(max(force_n, self.force_min_n), self.force_max_n)
        return self._poly(end) + self._slope(end) * (force_n - end)


def thrust_map_names() -> list[str]:
    """Names of the thrust maps that ship with the package."""
    return shipped_names("guidance/thrust_maps")


def resolve_thrust_map(name_or_path: str | Path) -> Path:
    """A path as given, or the shipped map of that name.

    Args:
        name_or_path: A file path, or a shipped name such as ``"cf21"``.

    Returns:
        The file.

    Raises:
        ThrustMapError: If it is neither.
    """
    found = find_file(name_or_path, "guidance/thrust_maps")
    if found is not None:
        return found
    raise ThrustMapError(
        "thrust map",
        str(name_or_path),
        f"an existing file or a shipped map: {', '.join(thrust_map_names())}",
    )


def load_thrust_map(name_or_path: str | Path) -> ThrustMap:
    """Read and validate a thrust map file (or a shipped map by name).

    Args:
        name_or_path: A TOML file, or a shipped name (`thrust_map_names`).

    Returns:
        The map.

    Raises:
        ThrustMapError: Naming the file, key, value and expectation.
    """
    path = resolve_thrust_map(name_or_path)
    doc = read_toml(path, ThrustMapError)
    try:
        return thrust_map_from_dict(doc)
    except ThrustMapError as exc:
        raise exc.with_source(str(path)) from None


def thrust_map_from_dict(doc: dict[str, Any]) -> ThrustMap:
    """Build a `ThrustMap` from parsed TOML, checking keys, types and ranges.

    Args:
        doc: The parsed map file.

    Returns:
        The map.

    Raises:
        ThrustMapError: Naming the key, value and expectation (no source;
            `load_thrust_map` adds the file).
    """
    root = TableReader(doc, error=ThrustMapError)
    root.allow(*_KEYS[""])
    force, command = _section(root, "force_n"), _section(root, "command")
    degree = root.integer("degree", low=1)
    coefficients = root.value("coefficients")
    if not isinstance(coefficients, list) or len(coefficients) != degree + 1:
        root.fail(
            "coefficients", coefficients, f"a list of degree + 1 = {degree + 1} numbers"
        )
    r_squared = root.number("r_squared", low=0, high=1)
    force_min = force.number("min", low=0, unit="N")
    return ThrustMap(
        profile=root.string("profile", non_empty=True),
        source=root.string("source", non_empty=True),
        coefficients=root.numbers("coefficients", degree + 1),
        force_min_n=force_min,
        force_max_n=force.number("max"),
        command_min_flying=command.integer("min_flying", low=1),
        command_max=command.integer("max", low=1),
        r_squared=r_squared,
    )


def _section(root: TableReader, name: str) -> TableReader:
    """The required table ``[name]``, its keys checked."""
    table = root.table(name)
    table.allow(*_KEYS[name])
    return table


def _not_nan(x: float, name: str) -> float:
    x = float(x)
    if math.isnan(x):
        raise ValueError(f"{name} is NaN")
    return x


def _horner(coefficients: Sequence[float], x: float) -> float:
    """Polynomial with coefficients highest power first, at x."""
    value = 0.0
    for c in coefficients:
        value = value * x + c
    return value


def _increasing(coefficients: Sequence[float], lo: float, hi: float) -> bool:
    """Whether the polynomial is strictly increasing on [lo, hi]."""
    derivative = Polynomial(coefficients[::-1]).deriv()
    if derivative(lo) <= 0.0 or derivative(hi) <= 0.0:
        return False
    roots = derivative.roots() if derivative.degree() > 0 else np.array([])
    return not any(abs(r.imag) < 1e-12 and lo <= r.real <= hi for r in roots)


def _bisect(
    poly: Callable[[float], float], target: float, lo: float, hi: float
) -> float:
    """The x in [lo, hi] with poly(x) = target, poly increasing (to 1 ulp)."""
    while True:
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            return mid
        if poly(mid) < target:
            lo = mid
        else:
            hi = mid
