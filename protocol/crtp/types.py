"""The log and param type codes, with their sizes and struct formats.

Log type byte (crtp.md §4): 1 uint8, 2 uint16, 3 uint32, 4 int8, 5 int16,
6 int32, 7 float, 8 FP16; in a log-block request the low nibble is the
"fetch as" (wire) type, the high nibble the "stored as" type.

Param type byte: the low nibble is the type (0 int8, 1 int16, 2 int32,
3 int64, 5 FP16, 6 float, 7 double, 8 uint8, 9 uint16, 10 uint32,
11 uint64); flags 0x40 read-only, 0x20 core, 0x10 extended.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from protocol.crtp.errors import CrtpError

PARAM_READ_ONLY = 0x40
PARAM_CORE = 0x20
PARAM_EXTENDED = 0x10
PARAM_TYPE_MASK = 0x0F
FP16_MAX = 65504.0
"""The largest finite half-precision value."""


@dataclass(frozen=True)
class ValueType:
    """One wire type.

    Attributes:
        code: the type code (log or param numbering).
        name: C name, e.g. ``"uint8_t"``.
        fmt: little-endian struct format, e.g. ``"<B"``.
    """

    code: int
    name: str
    fmt: str

    @property
    def size(self) -> int:
        """Bytes on the wire."""
        return struct.calcsize(self.fmt)

    @property
    def is_float(self) -> bool:
        """A floating-point type (float, double, FP16)."""
        return self.fmt[-1] in "fde"


def _table(rows: tuple[tuple[int, str, str], ...]) -> dict[int, ValueType]:
    return {code: ValueType(code, name, fmt) for code, name, fmt in rows}


LOG_TYPES = _table((
    (1, "uint8_t", "<B"), (2, "uint16_t", "<H"), (3, "uint32_t", "<I"),
    (4, "int8_t", "<b"), (5, "int16_t", "<h"), (6, "int32_t", "<i"),
    (7, "float", "<f"), (8, "FP16", "<e"),
))  # fmt: skip
"""Log type code -> type."""
PARAM_TYPES = _table((
    (0x00, "int8_t", "<b"), (0x01, "int16_t", "<h"), (0x02, "int32_t", "<i"),
    (0x03, "int64_t", "<q"), (0x05, "FP16", "<e"), (0x06, "float", "<f"),
    (0x07, "double", "<d"), (0x08, "uint8_t", "<B"), (0x09, "uint16_t", "<H"),
    (0x0A, "uint32_t", "<I"), (0x0B, "uint64_t", "<Q"),
))  # fmt: skip
"""Param type code (low nibble) -> type."""
LOG_FLOAT = LOG_TYPES[7]
LOG_UINT8, LOG_UINT16, LOG_INT8 = LOG_TYPES[1], LOG_TYPES[2], LOG_TYPES[4]
PARAM_FLOAT = PARAM_TYPES[0x06]
PARAM_UINT8, PARAM_UINT16, PARAM_UINT32 = (
    PARAM_TYPES[0x08],
    PARAM_TYPES[0x09],
    PARAM_TYPES[0x0A],
)


def log_type(code: int) -> ValueType:
    """The log type of a code (the low nibble of a type byte).

    Raises:
        CrtpError: ``crtp_malformed``, naming the code.
    """
    found = LOG_TYPES.get(code & 0x0F)
    if found is None:
        raise CrtpError(
            "crtp_malformed", f"log type {code & 0x0F}: expected 1 ... 8 (crtp.md §4)"
        )
    return found


def param_type(type_byte: int) -> ValueType:
    """The param type of a type byte (flags ignored).

    Raises:
        CrtpError: ``crtp_malformed``, naming the code.
    """
    found = PARAM_TYPES.get(type_byte & PARAM_TYPE_MASK)
    if found is None:
        raise CrtpError(
            "crtp_malformed",
            f"param type {type_byte & PARAM_TYPE_MASK}: expected one of "
            f"{sorted(PARAM_TYPES)}",
        )
    return found


def _integer_range(t: ValueType) -> tuple[int, int]:
    bits = 8 * t.size
    if t.fmt[-1].isupper():
        return 0, (1 << bits) - 1
    return -(1 << (bits - 1)), (1 << (bits - 1)) - 1


def coerce(t: ValueType, value: float) -> float | int:
    """``value`` converted to ``t`` as the firmware's C cast would, saturated.

    Floats go to integers by truncation toward zero and are clamped to the
    type's range (non-finite: 0); FP16 is clamped to its finite range.
    """
    if t.is_float:
        if t.fmt[-1] == "e" and math.isfinite(value):
            return max(-FP16_MAX, min(FP16_MAX, float(value)))
        return float(value)
    if not math.isfinite(value):
        return 0
    low, high = _integer_range(t)
    return max(low, min(high, int(value)))


def pack_value(t: ValueType, value: float) -> bytes:
    """``value`` on the wire as ``t`` (converted first, `coerce`)."""
    return struct.pack(t.fmt, coerce(t, value))


def unpack_value(t: ValueType, data: bytes) -> float | int:
    """The value of exactly ``t.size`` bytes.

    Raises:
        CrtpError: ``crtp_malformed`` when ``data`` is not ``t.size`` bytes.
    """
    if len(data) != t.size:
        raise CrtpError(
            "crtp_malformed",
            f"{t.name} value of {len(data)} bytes: expected {t.size}",
        )
    return struct.unpack(t.fmt, data)[0]
