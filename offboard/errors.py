"""Input errors that name the file, the key, the value and what was expected.

`InputError` is `protocol.config_file.InputError`, shared with ``sitl`` (its
profile errors) so that every file of the project reports bad input one way;
it is re-exported here so ``offboard`` code raises and catches it by this name.
"""

from __future__ import annotations

from protocol.config_file import InputError

__all__ = ["InputError"]
