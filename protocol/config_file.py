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

Every file is read within two limits before anything is built from it:
its size (`read_toml`'s ``max_bytes``, checked while reading) and its
nesting (``max_depth``: arrays, inline tables, tables and dotted keys,
each one level). The nesting of arrays and inline tables is measured on
the raw text before it is parsed (`value_nesting`), because the parser
recurses once per level and a deep enough file would end in a
RecursionError; the nesting of tables is measured on the parsed document
(`document_depth`, without recursion). A long value is shown shortened in
the messages (`shown`).

It lives in ``protocol/`` because ``offboard/`` and ``sitl/`` share nothing
else; it knows no file format, only TOML's types.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any, NoReturn, Self

MISSING = "a value (the key is required)"
"""What a missing required key is reported as expecting."""
MISSING_TABLE = "a section (it is required)"
"""What a missing required table is reported as expecting."""
MAX_BYTES = 1 << 20
"""Default size limit of a config file, bytes (1 MiB; the shipped ones are
under 5 kB)."""
MAX_DEPTH = 16
"""Default nesting limit of a config file, levels (the shipped ones nest at
most 5 deep: a swarm file's ``[[vehicles]][0].waypoints[0].position``)."""
SHOWN_CHARS = 160
"""A value's repr longer than this is shortened in the messages (`shown`)."""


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
        super().__init__(f"{where}{key} = {shown(value)}: expected {expected}")

    def with_source(self, source: str) -> Self:
        """The same error attributed to ``source`` (a file, or ``file:line``)."""
        return type(self)(self.key, self.value, self.expected, source)


def shown(value: object) -> str:
    """``repr(value)``, cut to `SHOWN_CHARS` with its length when it is longer.

    A 10 000-element list in a message would bury the key and the limit.
    """
    text = repr(value)
    if len(text) <= SHOWN_CHARS:
        return text
    size = f"{len(value)} items, " if isinstance(value, list | dict) else ""
    return f"{text[: SHOWN_CHARS - 40]}... ({size}{len(text)} characters)"


def is_finite_number(value: object) -> bool:
    """Whether ``value`` is a finite int or float (a bool is not a number)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return math.isfinite(value)


def read_toml(
    path: str | Path,
    error: type[InputError] = InputError,
    *,
    max_bytes: int = MAX_BYTES,
    max_depth: int = MAX_DEPTH,
) -> dict[str, Any]:
    """The parsed TOML document at ``path``, read within a size and a nesting limit.

    Args:
        path: The file (TOML is UTF-8 text).
        error: The `InputError` subclass to raise.
        max_bytes: The largest file accepted, bytes; no more than one byte
            beyond it is ever read (a device or a pipe is refused too).
        max_depth: The deepest nesting accepted (`value_nesting` on the raw
            text, then `document_depth`), levels.

    Returns:
        The document's top-level table.

    Raises:
        InputError: As ``error``, with ``path`` as source: key ``(file)`` if
            the file cannot be read, is larger than ``max_bytes``, is not
            UTF-8 or is not valid TOML; the key where the nesting passes
            ``max_depth`` (its line for the raw text) if it nests deeper.
    """
    source = str(path)
    try:
        data = _read_at_most(path, max_bytes + 1)
    except OSError as exc:
        raise error("(file)", exc.strerror, "a readable file", source) from None
    if len(data) > max_bytes:
        raise error(
            "(file)",
            f"more than {max_bytes} bytes",
            f"a file of at most {max_bytes} bytes ({max_bytes / 2**20:g} MiB)",
            source,
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error("(file)", str(exc), "a UTF-8 text file", source) from None
    depth, where = value_nesting(text)
    if depth > max_depth:
        raise error(
            where,
            f"arrays or inline tables nested {depth} deep",
            f"at most {max_depth} levels of nesting",
            source,
        )
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error("(file)", str(exc), "valid TOML", source) from None
    except RecursionError:  # not reached: value_nesting bounds the recursion
        raise error("(file)", "nested too deep", "valid TOML", source) from None
    depth, where = document_depth(doc, max_depth)
    if depth > max_depth:
        raise error(
            where,
            f"tables, arrays and dotted keys nested {depth} deep",
            f"at most {max_depth} levels of nesting",
            source,
        )
    return doc


def _read_at_most(path: str | Path, size: int) -> bytes:
    """Up to ``size`` bytes of the file at ``path``, never waiting for a writer.

    Opened non-blocking, so a named pipe nobody writes to reads as empty
    instead of blocking the command forever; then read blocking, so a pipe
    that has a writer is read to its end.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    try:
        os.set_blocking(fd, True)
    except OSError:
        os.close(fd)
        raise
    with os.fdopen(fd, "rb") as f:
        return f.read(size)


def value_nesting(text: str) -> tuple[int, str]:
    """The deepest nesting of arrays and inline tables in raw TOML, and where.

    A scan of the text as TOML tokenises it: brackets and braces count
    outside strings (basic, literal and both multi-line kinds, escapes
    honoured) and comments; a ``[`` that opens a line outside any value is
    a table header and does not count. It is what the parser recurses
    over, so a text it passes never recurses deeper than its result.

    Args:
        text: The TOML document.

    Returns:
        (depth, the key whose value first reaches it, as the errors name
        keys, with its line: ``[vehicle].mass (line 7)``); (0, "") for a
        document without arrays or inline tables.
    """
    depth, deepest, where = 0, 0, ""
    line, line_begin, table, key = 1, 0, "", ""
    seen: dict[str, int] = {}  # array-of-tables headers so far, for [[a]][i]
    i, n = 0, len(text)
    while (found := _TOKENS.search(text, i)) is not None:
        j = found.start()
        c = text[j]
        i = j + 1
        if c == "\n":
            line, line_begin = line + 1, i
        elif c == "#" or (c == "[" and depth == 0 and not text[line_begin:j].strip()):
            end = text.find("\n", j)  # a comment, or a table header: to the line end
            i = n if end < 0 else end
            if c == "[":
                table = _header_label(text[j:i], seen)
        elif c == "=":
            if depth == 0:
                key = text[line_begin:j].strip()
        elif c in "\"'":
            i, lines = _string_end(text, j)
            if lines:
                line, line_begin = line + lines, text.rfind("\n", 0, i) + 1
        elif c in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                where = f"{table}.{key}" if table else key
                where += f" (line {line})"
        else:
            depth = max(0, depth - 1)
    return deepest, where


def _header_label(header: str, seen: dict[str, int]) -> str:
    """A table header as the errors name its table: ``[a.b]``, ``[[a]][2]``."""
    body = header.split("#")[0].strip()
    if not body.startswith("[["):
        return body
    seen[body] = seen.get(body, -1) + 1
    return f"{body}[{seen[body]}]"


_TOKENS = re.compile(r"[\n#=\"'\[\]{}]")
"""What `value_nesting` stops at: newlines, comments, ``=``, quotes, brackets."""
_STRING_STOPS = {
    ('"', False): re.compile(r'["\\\n]'),
    ('"', True): re.compile(r'["\\]'),
    ("'", False): re.compile(r"['\n]"),
    ("'", True): re.compile(r"'"),
}
"""(quote, multi-line) -> what can end a string or escape within it."""


def _string_end(text: str, i: int) -> tuple[int, int]:
    """Where the string opening at ``text[i]`` ends, and the newlines it spans.

    Multi-line strings (three quotes) end after the next run of three or
    more of their quotes (up to two of which TOML counts as content);
    single-line ones after their quote or at the end of the line (an error
    the parser reports there). Backslash escapes only in basic strings.
    """
    quote = text[i]
    multi = text.startswith(quote * 3, i)
    stops = _STRING_STOPS[quote, multi]
    j, n = i + (3 if multi else 1), len(text)
    while (found := stops.search(text, j)) is not None:
        j = found.start()
        c = text[j]
        if c == "\\":
            j += 2
        elif c == "\n":
            return j, 0
        elif not multi:
            return j + 1, 0
        elif text.startswith(quote * 3, j):
            while j < n and text[j] == quote:  # the closing run
                j += 1
            return j, text.count("\n", i, j)
        else:
            j += 1
    return n, text.count("\n", i, n)


def document_depth(doc: dict[str, Any], limit: int) -> tuple[int, str]:
    """How deep a parsed document nests, and the first key deeper than ``limit``.

    Every table and array below the top level is one level; a dotted key
    or a sub-table header (``[a.b.c]``) makes one table per part. No
    recursion: a stack of (value, depth, path).

    Args:
        doc: The parsed document.
        limit: Depth beyond which the key is reported.

    Returns:
        (deepest level, the dotted path of the first value deeper than
        ``limit``, or "" when none is).
    """
    deepest, where = 0, ""
    stack: list[tuple[Any, int, str]] = [(doc, 0, "")]
    while stack:
        value, depth, path = stack.pop()
        deepest = max(deepest, depth)
        if depth > limit and not where:
            where = path
        if isinstance(value, dict):
            items = [(f"{path}.{k}" if path else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            items = [(f"{path}[{k}]", v) for k, v in enumerate(value)]
        else:
            continue
        stack.extend((v, depth + 1, p) for p, v in items if isinstance(v, dict | list))
    return deepest, where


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

    def tables(
        self,
        key: str,
        *,
        non_empty: bool = False,
        max_count: int | None = None,
        why: str = "",
    ) -> list[TableReader]:
        """The array of tables ``key`` (``[[key]]``), one reader per table.

        Args:
            key: The array's key.
            non_empty: Require at least one table (else a missing array is
                an empty one).
            max_count: The most tables accepted, if any; checked on the
                parsed list before any reader is made.
            why: Where the limit is explained, for the message (``"(docs/x.md)"``).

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
        if max_count is not None and len(value) > max_count:
            raise self.error(
                label,
                value,
                f"at most {max_count} tables (it has {len(value)})"
                + (f" {why}" if why else ""),
                self.source,
            )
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
