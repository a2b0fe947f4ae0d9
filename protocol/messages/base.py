"""What every message of the subset shares: units, shapes and wire names.

A message class lists in ``wire_fields`` each field that does not travel as
it is (`FieldSpec` kinds below): a float tuple of fixed length (`Floats`),
possibly renamed or scaled on the wire, a tuple spread over one wire scalar
per element (`Split`), an SI scalar carried as a scaled integer (`Scaled`),
ASCII text (`Text`) or a zero-padded byte array (`Blob`). Every other field
has its pymavlink name and is in wire units already. `BaseMessage`
normalises the listed fields after construction and converts all fields in
``to_wire`` / ``from_wire``, so no message class writes its own. Per class,
the table is compiled once into plain copies (whole values and tuple
elements) and the few conversions: encoding stays as cheap as the
hand-written dicts it replaces (the SITL encodes ~200 messages per vehicle
second).
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from functools import cache
from types import MappingProxyType
from typing import Any, ClassVar, Self

from protocol.errors import ProtocolError

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
Wire = dict[str, Any]

NAN_COV21 = (math.nan,) + (0.0,) * 20
"""An unknown 6x6 covariance (upper triangle, first element NaN)."""
NAN3 = (math.nan, math.nan, math.nan)
ZERO3 = (0.0, 0.0, 0.0)
ZERO4 = (0.0, 0.0, 0.0, 0.0)
IDENTITY_Q = (1.0, 0.0, 0.0, 0.0)
"""The identity rotation [w, x, y, z]."""


@dataclass(frozen=True)
class Scale:
    """An integer wire unit: SI value = raw * num / den; ``unknown`` <-> NaN."""

    num: int
    den: int
    unknown: int | None = None

    def si(self, raw: int) -> float:
        """Convert a raw wire integer to SI (NaN for the sentinel)."""
        if self.unknown is not None and raw == self.unknown:
            return math.nan
        return raw * self.num / self.den

    def raw(self, value: float, name: str) -> int:
        """Convert an SI value to the raw wire integer (sentinel for NaN)."""
        if math.isnan(value) and self.unknown is not None:
            return self.unknown
        if not math.isfinite(value):
            raise ProtocolError(f"{name} = {value}: expected a finite number")
        return round(value * self.den / self.num)


MV = Scale(1, 1000, 65535)  # mV -> V, UINT16_MAX unknown
MV_EXT = Scale(1, 1000, 0)  # mV -> V, 0 unused (BATTERY_STATUS.voltages_ext)
CA = Scale(1, 100, -1)  # cA -> A, -1 unknown
PERCENT = Scale(1, 1, -1)  # % -> %, -1 unknown
DECI_PERCENT = Scale(1, 10)  # d% -> %
CENTI_PERCENT = Scale(1, 100)  # c% -> %
CDEGC = Scale(1, 100, 32767)  # cdegC -> °C, INT16_MAX unknown
MAH = Scale(36, 10, -1)  # mAh -> C, -1 unknown
HJ = Scale(100, 1, -1)  # hJ -> J, -1 unknown
DEGE7 = Scale(1, 10**7)  # degE7 -> deg
MM = Scale(1, 1000)  # mm -> m


class FieldSpec:
    """How one dataclass field is checked and carried on the wire.

    The base is a field carried unchanged under its own name, with no
    normalisation; fields without a spec are treated the same way.
    Subclasses that convert the value (``wire_names`` is None) implement
    ``put`` and ``take``.
    """

    def wire_names(self, name: str) -> str | tuple[str, ...] | None:
        """Where field ``name`` travels unconverted, for `BaseMessage` to copy.

        Returns:
            One wire field's name (the whole value), one name per element of
            a tuple, or None if ``put`` and ``take`` convert the value.
        """
        return name

    def normalise(self, msg: object, name: str) -> None:
        """Check (and convert in place) the field ``name`` of a new ``msg``."""

    def put(self, wire: Wire, name: str, value: Any, label: str) -> None:
        """Write ``value`` of field ``name`` into ``wire``, in wire units.

        ``label`` (``Class.field``) names the field in error messages.
        """
        raise NotImplementedError(f"{label} is copied, not converted")

    def take(self, wire: Mapping[str, Any], name: str, values: dict) -> None:
        """Read field ``name`` from decoded ``wire`` fields into ``values``."""
        raise NotImplementedError(f"{name} is copied, not converted")


@dataclass(frozen=True)
class Floats(FieldSpec):
    """A tuple of exactly ``size`` floats, in one wire array field.

    Attributes:
        size: Number of elements.
        wire: The wire field's name if it differs from the dataclass field's
            (``q_ned_frd`` -> ``q``).
        scale: Integer wire unit of every element, if not float on the wire.
        optional: Absent from decoded fields (an extension pymavlink's
            dialect lacks) means the dataclass default.
    """

    size: int
    wire: str | None = None
    scale: Scale | None = None
    optional: bool = False

    def wire_names(self, name: str) -> str | None:
        """The wire array's name, or None if scaled or optional (converted)."""
        if self.scale is not None or self.optional:
            return None
        return self.wire or name

    def normalise(self, msg: object, name: str) -> None:
        """Make the field a tuple of ``size`` floats or raise ProtocolError."""
        object.__setattr__(msg, name, _floats(msg, name, self.size))

    def put(self, wire: Wire, name: str, value: Any, label: str) -> None:
        """Write the tuple (a list of raw integers if scaled)."""
        scale = self.scale
        wire[self.wire or name] = (
            value if scale is None else [scale.raw(v, label) for v in value]
        )

    def take(self, wire: Mapping[str, Any], name: str, values: dict) -> None:
        """Read the array (to SI if scaled); skip it if optional and absent."""
        key = self.wire or name
        if self.optional and key not in wire:
            return
        scale = self.scale
        values[name] = (
            wire[key] if scale is None else tuple(scale.si(v) for v in wire[key])
        )


class Split(FieldSpec):
    """A float tuple carried as one wire scalar per element, in this order."""

    def __init__(self, *names: str) -> None:
        """Name the wire fields: ``Split("x", "y", "z")`` for ``pos_ned``."""
        self.names = names

    def wire_names(self, name: str) -> tuple[str, ...]:
        """One wire scalar per element."""
        return self.names

    def normalise(self, msg: object, name: str) -> None:
        """Make the field a tuple of ``len(names)`` floats or raise ProtocolError."""
        object.__setattr__(msg, name, _floats(msg, name, len(self.names)))


@dataclass(frozen=True)
class Scaled(FieldSpec):
    """An SI scalar carried as an integer wire field in ``scale`` units.

    Attributes:
        wire: The wire field's name (``voltage_battery_v`` -> ``voltage_battery``).
        scale: Its integer unit, and the sentinel that stands for NaN.
    """

    wire: str
    scale: Scale

    def wire_names(self, name: str) -> None:
        """None: converted."""
        return None

    def put(self, wire: Wire, name: str, value: Any, label: str) -> None:
        """Write the raw integer (raises ProtocolError if not finite)."""
        wire[self.wire] = self.scale.raw(value, label)

    def take(self, wire: Mapping[str, Any], name: str, values: dict) -> None:
        """Read the raw integer as SI (NaN for the sentinel)."""
        values[name] = self.scale.si(wire[self.wire])


@dataclass(frozen=True)
class Text(FieldSpec):
    """ASCII text of at most ``size`` characters (a char array on the wire)."""

    size: int

    def wire_names(self, name: str) -> None:
        """None: converted (ASCII bytes on the wire, ``?`` for others off it)."""
        return None

    def normalise(self, msg: object, name: str) -> None:
        """Raise ProtocolError unless the field is short enough ASCII text."""
        value = getattr(msg, name)
        ok = isinstance(value, str) and value.isascii() and len(value) <= self.size
        _check(ok, msg, name, value, f"ASCII text of at most {self.size} characters")

    def put(self, wire: Wire, name: str, value: Any, label: str) -> None:
        """Write the text as ASCII bytes (a pymavlink char array)."""
        wire[name] = value.encode("ascii")

    def take(self, wire: Mapping[str, Any], name: str, values: dict) -> None:
        """Read received text; non-ASCII characters become ``?``.

        pymavlink decodes char arrays as ASCII with replacement characters.
        """
        values[name] = str(wire[name]).encode("ascii", "replace").decode()


@dataclass(frozen=True)
class Blob(FieldSpec):
    """Bytes, zero-padded to the wire array's ``size``."""

    size: int

    def normalise(self, msg: object, name: str) -> None:
        """Make the field ``size`` bytes (padded) or raise ProtocolError."""
        object.__setattr__(msg, name, _blob(msg, name, self.size))


PLAIN = FieldSpec()
"""The spec of a field that ``wire_fields`` does not list."""


def wire_map(**specs: FieldSpec) -> Mapping[str, FieldSpec]:
    """A read-only ``wire_fields`` table: dataclass field name -> its spec."""
    return MappingProxyType(specs)


class BaseMessage:
    """Normalisation and the wire mapping of every message of the subset.

    Subclasses are frozen, keyword-only dataclasses that set ``mavlink_name``
    and, for fields that are not plain, ``wire_fields``.
    """

    mavlink_name: ClassVar[str]
    wire_fields: ClassVar[Mapping[str, FieldSpec]] = wire_map()

    def __post_init__(self) -> None:
        for name, spec in self.wire_fields.items():
            spec.normalise(self, name)

    def to_wire(self) -> Wire:
        """Fields under their pymavlink names, in wire units."""
        layout = _layout(type(self))
        values = vars(self)
        wire = {key: values[name] for key, name in layout.copies}
        for key, name, i in layout.spread:
            wire[key] = values[name][i]
        for name, spec, label in layout.converted:
            spec.put(wire, name, values[name], label)
        return wire

    @classmethod
    def from_wire(cls, wire: Mapping[str, Any]) -> Self:
        """Build the message from decoded pymavlink fields (wire units).

        Non-ASCII characters of received text (pymavlink decodes char arrays
        as ASCII with replacement) become ``?``.
        """
        layout = _layout(cls)
        values = {name: wire[key] for key, name in layout.copies}
        for name, keys in layout.gathers:
            values[name] = tuple(wire[key] for key in keys)
        for name, spec, _ in layout.converted:
            spec.take(wire, name, values)
        return cls(**values)


@dataclass(frozen=True)
class _Layout:
    """One message class's fields, sorted once for ``to_wire``/``from_wire``.

    Attributes:
        copies: ``(wire name, field)`` of the fields carried whole, unchanged.
        spread: ``(wire name, field, index)`` of each element carried alone.
        gathers: ``(field, wire names)`` of the same, by field.
        converted: ``(field, spec, "Class.field")`` of the fields whose spec
            converts them, in declaration order (the order in which conversion
            errors are found).
    """

    copies: tuple[tuple[str, str], ...]
    spread: tuple[tuple[str, str, int], ...]
    gathers: tuple[tuple[str, tuple[str, ...]], ...]
    converted: tuple[tuple[str, FieldSpec, str], ...]


@cache
def _layout(cls: type[BaseMessage]) -> _Layout:
    """The `_Layout` of ``cls``, built on first use."""
    names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
    unknown = cls.wire_fields.keys() - set(names)
    if unknown:
        raise TypeError(f"{cls.__name__}.wire_fields names no field: {unknown}")
    routes = {n: cls.wire_fields.get(n, PLAIN).wire_names(n) for n in names}
    whole = [(keys, n) for n, keys in routes.items() if isinstance(keys, str)]
    split = [(n, keys) for n, keys in routes.items() if isinstance(keys, tuple)]
    return _Layout(
        copies=tuple(whole),
        spread=tuple((key, n, i) for n, keys in split for i, key in enumerate(keys)),
        gathers=tuple(split),
        converted=tuple(
            (n, spec, f"{cls.__name__}.{n}")
            for n, spec in cls.wire_fields.items()
            if routes[n] is None
        ),
    )


@dataclass(frozen=True)
class Unknown:
    """A valid frame of a message outside this subset (never encoded).

    Attributes:
        msg_id: MAVLink message id.
        name: MAVLink message name from the dialect, e.g. ``"GPS_RAW_INT"``.
    """

    msg_id: int
    name: str


def _floats(msg: object, name: str, size: int) -> tuple[float, ...]:
    value = getattr(msg, name)
    try:
        floats = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        floats = ()
    _check(len(floats) == size, msg, name, value, f"{size} numbers")
    return floats


def _blob(msg: object, name: str, size: int) -> bytes:
    value = getattr(msg, name)
    try:
        ok = isinstance(value, bytes | bytearray | list | tuple)
        blob = bytes(value) if ok else b""
    except ValueError:
        ok, blob = False, b""
    _check(ok and len(blob) <= size, msg, name, value, f"at most {size} bytes")
    return blob.ljust(size, b"\0")


def _check(ok: bool, msg: object, name: str, value: object, expected: str) -> None:
    if not ok:
        cls = type(msg).__name__
        raise ProtocolError(f"{cls}.{name} = {value!r}: expected {expected}")
