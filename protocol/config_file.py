"""Config files: one TOML reader and validator for missions, maps and profiles.

Mission and swarm files (``offboard.mission``), thrust maps
(``offboard.guidance.thrust_map``) and SITL vehicle profiles
(``sitl.profile``) are TOML files checked key by key. This module is the
one place that reads them: `read_toml` parses a file, `TableReader` gives
typed, validated access to one table of it, and every failure is an
`InputError` (or the caller's subclass of it) whose message names the
file, the key, the value and what was expected::

    cf21.toml: [airframe].mass_kg = -1.0: expected a number > 0
    m.toml: [[waypoints]][1].time = 'x': expected a number
    m.toml: [vehicle].mas = 0.019: expected a known key of [vehicle]: mass, ...

Keys are named the way TOML writes them: ``name`` at the top level,
``[vehicle].mass`` in a table, ``[controller.roll_rate].kp`` in a sub-table
and ``[[waypoints]][1].time`` in the second table of an array of tables.

It lives in ``protocol/`` because ``offboard/`` and ``sitl/`` share nothing
else; it knows no file format, only TOML's types.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NoReturn, Self

MISSING = "a value (the key is required)"
"""What a missing required key is reported as expecting."""
MISSING_TABLE = "a section (it is required)"
"""What a missing required table is reported as expecting."""


class InputError(ValueError):
    """A value from a file or the command line is missing, mistyped or wrong.

    The message reads ``source: key = value: expected ...``, for example
    ``t.toml: [vehicle].mass = -1.0: expected > 0 kg``. Every subclass
    takes the same arguments in the same order, so `with_source` works
    for all of them.

    Attributes:
        key: where the value sits (``[vehicle].mass``, a CSV column, ...).
        value: the offending value (None when missing).
        expected: what was expected instead.
        source: the file (``file:line`` for a CSV row), when known.
    """

    def __init__(self, key: str, value: object, expected: str, source: str = ""):
        self.key = key
        self.value = value
        self.expected = expected
        self.source = source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key} = {value!r}: expected {expected}")

    def with_source(self, source: str) -> Self:
        """The same error attributed to ``source`` (a file, or ``file:line``)."""
        return type(self)(self.key, self.value, self.expected, source)


def is_finite_number(value: object) -> bool:
    """Whether ``value`` is a finite int or float (a bool is not a number)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return math.isfinite(value)


def read_toml(path: str | Path, error: type[InputError] = InputError) -> dict[str, Any]:
    """The parsed TOML document at ``path``.

    Args:
        path: The file (TOML is UTF-8 text).
        error: The `InputError` subclass to raise.

    Returns:
        The document's top-level table.

    Raises:
        InputError: As ``error``, key ``(file)``, with ``path`` as source,
            if the file cannot be read, is not UTF-8 or is not valid TOML.
    """
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise error("(file)", exc.strerror, "a readable file", str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise error("(file)", str(exc), "valid TOML", str(path)) from None
    except UnicodeDecodeError as exc:
        raise error("(file)", str(exc), "a UTF-8 text file", str(path)) from None


class TableReader:
    """Typed, validated access to one TOML table.

    Each accessor returns the value of a key after checking its type and
    range, and raises ``error`` naming the key (`name`), the value and what
    was expected otherwise. Lengths and ranges are checked on the parsed
    value, before anything is built from it.

    Attributes:
        data: The table as parsed.
        label: The table as TOML names it: ``""`` for the top level,
            ``[vehicle]``, ``[controller.roll_rate]``, ``[[waypoints]][1]``.
        source: The file, for the error messages ("" when unknown, e.g. a
            parsed document whose caller adds the file with `with_source`).
        error: The `InputError` subclass raised.
    """

    def __init__(
        self,
        data: dict[str, Any],
        *,
        label: str = "",
        source: str = "",
        error: type[InputError] = InputError,
    ):
        self.data = data
        self.label = label
        self.source = source
        self.error = error

    def __contains__(self, key: str) -> bool:
        """Whether the table has ``key``."""
        return key in self.data

    def name(self, key: str) -> str:
        """``key`` as the errors name it: ``key`` at the top, else ``label.key``."""
        return f"{self.label}.{key}" if self.label else key

    def fail(self, key: str, value: object, expected: str) -> NoReturn:
        """Raise ``error`` for ``key`` of this table.

        Args:
            key: The key, relative to this table.
            value: The offending value (None when missing).
            expected: What was expected instead.
        """
        raise self.error(self.name(key), value, expected, self.source)

    def allow(self, *keys: str) -> None:
        """Fail on the first (sorted) key of this table not in ``keys``.

        Unknown keys are errors so that a typo never silently drops a value.
        """
        unknown = sorted(set(self.data) - set(keys))
        if unknown:
            where = self.label or "the top level"
            known = ", ".join(sorted(keys))
            self.fail(
                unknown[0], self.data[unknown[0]], f"a known key of {where}: {known}"
            )

    def get(self, key: str, default: Any = None) -> Any:
        """The raw value of an optional key, unchecked, or ``default``."""
        return self.data.get(key, default)

    def value(self, key: str) -> Any:
        """The raw value of a required key, unchecked (fails if missing)."""
        if key not in self.data:
            self.fail(key, None, MISSING)
        return self.data[key]

    def table(self, key: str) -> TableReader:
        """The required sub-table ``key``, as a reader.

        Errors name it as TOML does: ``[key]`` below the top level,
        ``[label.key]`` below a table.
        """
        label = self._table_label(key)
        if key not in self.data:
            raise self.error(label, None, MISSING_TABLE, self.source)
        value = self.data[key]
        if not isinstance(value, dict):
            raise self.error(label, value, "a table", self.source)
        return TableReader(value, label=label, source=self.source, error=self.error)

    def tables(self, key: str, *, non_empty: bool = False) -> list[TableReader]:
        """The array of tables ``key`` (``[[key]]``), one reader per table.

        Args:
            key: The array's key.
            non_empty: Require at least one table (else a missing array is
                an empty one).

        Returns:
            Readers labelled ``[[key]][0]``, ``[[key]][1]``, ...
        """
        label = f"[[{key}]]" if not self.label else self.name(key)
        expected = "a non-empty array of tables" if non_empty else "an array of tables"
        value = self.data.get(key, None if non_empty else [])
        if (
            not isinstance(value, list)
            or (non_empty and not value)
            or not all(isinstance(t, dict) for t in value)
        ):
            raise self.error(label, value, expected, self.source)
        return [
            TableReader(t, label=f"{label}[{i}]", source=self.source, error=self.error)
            for i, t in enumerate(value)
        ]

    def string(self, key: str, *, non_empty: bool = False) -> str:
        """A required string (with ``non_empty``: not blank)."""
        value = self.value(key)
        if not isinstance(value, str) or (non_empty and not value.strip()):
            self.fail(key, value, "a non-empty string" if non_empty else "a string")
        return value

    def choice(self, key: str, options: tuple[str, ...]) -> str:
        """A required string, one of ``options``."""
        value = self.string(key)
        if value not in options:
            self.fail(key, value, "one of " + ", ".join(repr(o) for o in options))
        return value

    def boolean(self, key: str) -> bool:
        """A required ``true`` or ``false``."""
        value = self.value(key)
        if not isinstance(value, bool):
            self.fail(key, value, "true or false")
        return value

    def number(
        self,
        key: str,
        *,
        low: float | None = None,
        high: float | None = None,
        positive: bool = False,
        unit: str = "",
        default: float | None = None,
    ) -> float:
        """A finite number (int or float; not a bool), optionally in a range.

        Args:
            key: The key.
            low: Smallest allowed value (inclusive), if any.
            high: Largest allowed value (inclusive), if any.
            positive: Require > 0 (instead of ``low``).
            unit: The unit, for the message (``"a number >= 0 N"``).
            default: Returned as given when the key is missing; None makes
                the key required.

        Returns:
            The value as a float.
        """
        if default is not None and key not in self.data:
            return default
        value = self.value(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(key, value, "a number")
        if not math.isfinite(value):
            self.fail(key, value, "a finite number")
        if not _in_range(value, low, high, positive):
            self.fail(key, value, _range_text("a number", low, high, positive, unit))
        return float(value)

    def integer(
        self, key: str, *, low: int | None = None, high: int | None = None
    ) -> int:
        """A required integer (not a bool), optionally in ``[low, high]``."""
        value = self.value(key)
        if isinstance(value, bool) or not isinstance(value, int):
            self.fail(key, value, "an integer")
        if not _in_range(value, low, high, positive=False):
            self.fail(key, value, _range_text("an integer", low, high, False, ""))
        return value

    def numbers(
        self,
        key: str,
        count: int | None = None,
        *,
        positive: bool = False,
        increasing: bool = False,
        free: float | None = None,
    ) -> tuple[float, ...]:
        """A required list of finite numbers (a vector, a table column).

        The length is checked before any element is converted.

        Args:
            key: The key.
            count: The required length, or None for any.
            positive: Require every element > 0.
            increasing: Require strictly increasing elements.
            free: If given, the string ``"free"`` is allowed as an element
                and becomes this value (a mission's open component: NaN,
                -inf or +inf); it skips the other checks.

        Returns:
            The elements as floats.
        """
        value = self.value(key)
        allowed = 'numbers or "free"' if free is not None else "numbers"
        shape = f"a list of {count or 'some'} {allowed}"
        if not isinstance(value, list) or (count is not None and len(value) != count):
            self.fail(key, value, shape)
        out = []
        for x in value:
            if free is not None and x == "free":
                out.append(free)
                continue
            if isinstance(x, bool) or not isinstance(x, int | float):
                self.fail(key, value, shape)
            if not math.isfinite(x):
                self.fail(key, value, f"finite {allowed}")
            if positive and x <= 0:
                self.fail(key, value, "numbers > 0")
            out.append(float(x))
        if increasing and any(b <= a for a, b in _pairs(out)):
            self.fail(key, value, "strictly increasing numbers")
        return tuple(out)

    def _table_label(self, key: str) -> str:
        """The TOML name of sub-table ``key``: ``[key]``, ``[a.b.key]``, ..."""
        if not self.label:
            return f"[{key}]"
        if self.label.startswith("[[") or not self.label.endswith("]"):
            return self.name(key)  # below an array element: [[a]][0].key
        return f"{self.label[:-1]}.{key}]"


def _in_range(
    value: float, low: float | None, high: float | None, positive: bool
) -> bool:
    """Whether ``value`` is > 0 (if ``positive``) and in ``[low, high]``."""
    if positive and value <= 0:
        return False
    if low is not None and value < low:
        return False
    return high is None or value <= high


def _range_text(
    what: str, low: float | None, high: float | None, positive: bool, unit: str
) -> str:
    """``"a number > 0"``, ``"an integer in [1, 65535]"``, ... with the unit."""
    if positive:
        text = f"{what} > 0"
    elif low is not None and high is not None:
        text = f"{what} in [{low}, {high}]"
    elif low is not None:
        text = f"{what} >= {low}"
    elif high is not None:
        text = f"{what} <= {high}"
    else:
        text = what
    return f"{text} {unit}" if unit else text


def _pairs(values: list[float]) -> Iterable[tuple[float, float]]:
    """Consecutive pairs ``(values[i], values[i + 1])``."""
    return zip(values, values[1:], strict=False)
