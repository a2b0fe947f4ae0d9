"""Input errors that name the file, the key, the value and what was expected."""

from __future__ import annotations

from typing import Self


class InputError(ValueError):
    """A value from a file or the command line is missing, mistyped or wrong.

    The message reads ``source: key = value: expected ...``, for example
    ``t.toml: [vehicle].mass = -1.0: expected > 0 kg``.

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
        """The same error attributed to ``source``."""
        return type(self)(self.key, self.value, self.expected, source)
