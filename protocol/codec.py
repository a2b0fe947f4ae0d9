"""Message dataclasses to MAVLink 2 frames and back, with pymavlink; no sockets.

One ``Codec`` per link wraps one generated ``MAVLink`` object of the
``common`` dialect (imported directly, never through ``mavutil``), which
holds the outgoing sequence number and the signing state.

Decoding rules (``decode`` never raises; a dropped frame is counted in
``Codec.rejected`` under its reason):

- UDP is datagram-framed, so ``decode(datagram)`` frames the bytes itself
  and hands each frame to ``MAVLink.decode`` (the function ``parse_buffer``
  ends in). No parser state survives a datagram, so a truncated datagram
  cannot poison the next one. Bytes before a start marker are one
  ``"garbage"`` count per run; a frame running past the end of the datagram
  is ``"truncated"`` and ends the datagram; a complete but bad frame
  (``"bad_crc"``, ``"bad_flags"``, ``"unsigned"``, ``"bad_signature"``,
  ``"old_timestamp"``, ``"unknown_id"``, ``"malformed"``) is skipped whole.
- MAVLink 1 frames of messages in the dialect are decoded and reported with
  ``mavlink_version=1`` (MAVProxy and other pymavlink clients speak v1 until
  they hear v2). They cannot be signed, so with signing configured they
  count as ``"unsigned"`` unless the message is in ``accept_unsigned``.
  ``encode`` always writes MAVLink 2.
- Messages of the dialect outside the subset decode to
  ``Unknown(msg_id, name)`` after the same CRC and signature checks. Ids the
  dialect does not know (e.g. PROTOCOL_VERSION, 300) cannot be CRC-checked
  (no crc_extra), so they are dropped as ``"unknown_id"``.
- ``SET_ATTITUDE_TARGET.thrust_body`` is missing from pymavlink 2.4.50's
  dialect; it is written into and read from payload bytes 39..51 here
  (crc_extra is unchanged by extensions; MAVLink 2 trims trailing zeros, so
  zeros cost nothing).
- Signing (``protocol.signing``): with a key, only frames signed with it are
  accepted, except messages named in ``accept_unsigned``, which pass
  unsigned or with a bad signature (as in pymavlink and the C library);
  ``Received.signed`` is True only for a verified signature. Without a key,
  signed frames are accepted unverified (``signed=False``). pymavlink records a stream's
  timestamp before comparing the signature, so a forged frame with a huge
  timestamp would lock the real sender out; the codec restores the replay
  state after every frame that did not verify. Outgoing timestamps are kept
  at least at the wall clock (pymavlink only adds 1 per frame).
"""

import struct
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from pymavlink.dialects.v20 import common as mavlink2

from protocol.errors import DecodeError, ProtocolError
from protocol.messages import MESSAGE_TYPES, Message, Unknown
from protocol.signing import SigningConfig, signing_timestamp

_MAGIC_V1 = mavlink2.PROTOCOL_MARKER_V1
_MAGIC_V2 = mavlink2.PROTOCOL_MARKER_V2
_HEADER_LEN = MappingProxyType({_MAGIC_V1: 6, _MAGIC_V2: 10})
_CRC_LEN = 2
_SIGNATURE_LEN = mavlink2.MAVLINK_SIGNATURE_BLOCK_LEN
_IFLAG_SIGNED = mavlink2.MAVLINK_IFLAG_SIGNED
_NEW_STREAM_WINDOW = 6_000_000  # pymavlink: a new stream may lag 60 s [10 µs]

_PYMAVLINK_CLASSES: Mapping[str, type[mavlink2.MAVLink_message]] = MappingProxyType(
    {cls.msgname: cls for cls in mavlink2.mavlink_map.values()}
)


@dataclass(frozen=True)
class _Extension:
    """A wire field newer than pymavlink's dialect, at a payload offset."""

    name: str
    offset: int
    layout: struct.Struct


_EXTRA_EXTENSIONS: Mapping[str, tuple[_Extension, ...]] = MappingProxyType(
    {"SET_ATTITUDE_TARGET": (_Extension("thrust_body", 39, struct.Struct("<3f")),)}
)


@dataclass(frozen=True)
class Received:
    """One accepted frame.

    Attributes:
        message: The message dataclass, or ``Unknown`` outside the subset.
        src_system: Sender sysid.
        src_component: Sender compid.
        seq: Sender's sequence number, 0..255.
        signed: True only if the signature was verified with our key.
        mavlink_version: 1 or 2.
        raw: The frame's bytes, exactly as received.
    """

    message: Message | Unknown
    src_system: int
    src_component: int
    seq: int
    signed: bool
    mavlink_version: int
    raw: bytes


class Codec:
    """Encode and decode the MAVLink subset for one link.

    Attributes:
        rejected: Dropped frames by reason (see the module docstring).
    """

    def __init__(
        self, system_id: int, component_id: int, signing: SigningConfig | None = None
    ) -> None:
        """Create the codec.

        Args:
            system_id: Our sysid, 1..255 (MAVSDK ignores sysid 0).
            component_id: Our compid, 0..255 (1 = autopilot).
            signing: Sign outgoing and require signed incoming frames.

        Raises:
            ProtocolError: An id is out of range, or ``accept_unsigned`` names
                a message the dialect does not have.
        """
        _check_id("system_id", system_id, 1)
        _check_id("component_id", component_id, 0)
        self._mav = mavlink2.MAVLink(
            file=None, srcSystem=system_id, srcComponent=component_id
        )
        self._mav.robust_parsing = True  # decode() below never uses the buffer
        self._signing = signing
        self.rejected: Counter[str] = Counter()
        if signing is not None:
            _apply_signing(self._mav, signing)

    @property
    def system_id(self) -> int:
        """Our sysid."""
        return self._mav.srcSystem

    @property
    def component_id(self) -> int:
        """Our compid."""
        return self._mav.srcComponent

    @property
    def signing(self) -> SigningConfig | None:
        """The signing configuration, if any."""
        return self._signing

    def encode(self, msg: Message) -> bytes:
        """Encode one message as a MAVLink 2 frame (signed if configured).

        Each call uses the next sequence number (mod 256).

        Args:
            msg: A message dataclass of ``protocol.messages``.

        Returns:
            The frame.

        Raises:
            ProtocolError: ``msg`` is not of the subset, or a field does not
                fit its wire type (e.g. sysid 300, a float in an int field).
        """
        if MESSAGE_TYPES.get(getattr(msg, "mavlink_name", "")) is not type(msg):
            raise ProtocolError(
                f"cannot encode {msg!r}: expected a message of protocol.messages"
            )
        wire = msg.to_wire()
        extras = [(ext, wire.pop(ext.name)) for ext in _extensions(msg.mavlink_name)]
        try:
            pmsg = _PYMAVLINK_CLASSES[msg.mavlink_name](**wire)
            if self._mav.signing.sign_outgoing:
                now = signing_timestamp(time.time())
                self._mav.signing.timestamp = max(self._mav.signing.timestamp, now)
            frame = _pack(self._mav, pmsg, extras) if extras else pmsg.pack(self._mav)
        except (struct.error, TypeError, ValueError, OverflowError) as exc:
            raise ProtocolError(f"cannot encode {msg!r}: {exc}") from exc
        self._mav.seq = (self._mav.seq + 1) % 256  # pack() does not advance it
        return frame

    def decode(self, data: bytes) -> list[Received]:
        """Decode every acceptable frame of one datagram; never raises.

        Args:
            data: One UDP datagram (any bytes).

        Returns:
            The accepted frames in order; everything else is counted in
            ``rejected``.
        """
        data = bytes(data)
        received = []
        i = 0
        while i < len(data):
            start = _next_magic(data, i)
            if start > i:
                self.rejected["garbage"] += 1
            if start == len(data):
                break
            size = _frame_size(data, start)
            if size is None or start + size > len(data):
                self.rejected["truncated"] += 1
                break
            try:
                received.append(self.decode_frame(data[start : start + size]))
            except DecodeError as exc:
                self.rejected[exc.reason] += 1
            except Exception:  # noqa: BLE001 - the contract is "never raises"
                self.rejected["internal_error"] += 1
            i = start + size
        return received

    def decode_frame(self, frame: bytes) -> Received:
        """Decode exactly one frame, strictly.

        Args:
            frame: One complete MAVLink 1 or 2 frame.

        Returns:
            The accepted frame.

        Raises:
            DecodeError: With ``reason`` as counted by ``decode``.
        """
        frame = bytes(frame)
        size = _frame_size(frame, 0)
        if size is None or size > len(frame):
            reason = "truncated" if frame[:1] in (b"\xfd", b"\xfe") else "garbage"
            raise DecodeError(reason, frame)
        if size < len(frame):
            raise DecodeError("bad_length", frame, f"frame is {size} bytes")
        if frame[0] == _MAGIC_V2 and frame[2] & ~_IFLAG_SIGNED:
            raise DecodeError("bad_flags", frame, f"incompat_flags {frame[2]:#04x}")
        if _msg_id(frame) not in mavlink2.mavlink_map:
            raise DecodeError("unknown_id", frame, f"msg_id {_msg_id(frame)}")
        pmsg = self._checked_decode(frame)
        try:
            message = _to_dataclass(pmsg, frame)
        except (ProtocolError, KeyError, TypeError, ValueError, struct.error) as exc:
            raise DecodeError("malformed", frame, str(exc)) from exc
        return Received(
            message=message,
            src_system=pmsg.get_srcSystem(),
            src_component=pmsg.get_srcComponent(),
            seq=pmsg.get_seq(),
            signed=pmsg.get_signed(),
            mavlink_version=1 if frame[0] == _MAGIC_V1 else 2,
            raw=frame,
        )

    def _checked_decode(self, frame: bytes) -> mavlink2.MAVLink_message:
        """Run pymavlink's CRC, signature and payload checks on one frame."""
        signing = self._mav.signing
        streams = dict(signing.stream_timestamps)
        own_timestamp = signing.timestamp
        try:
            pmsg = self._mav.decode(bytearray(frame))
        except mavlink2.MAVError as exc:
            signing.stream_timestamps = streams
            reason = _reason(exc.message, frame, streams, own_timestamp)
            raise DecodeError(reason, frame, exc.message) from exc
        if not pmsg.get_signed():
            signing.stream_timestamps = streams
        return pmsg


def _check_id(name: str, value: int, low: int) -> None:
    if not isinstance(value, int) or not low <= value <= 255:
        raise ProtocolError(f"Codec {name} = {value!r}: expected {low}..255")


def _apply_signing(mav: mavlink2.MAVLink, config: SigningConfig) -> None:
    """Configure pymavlink's signing state from ``config``."""
    unknown = sorted(config.accept_unsigned - _PYMAVLINK_CLASSES.keys())
    if unknown:
        raise ProtocolError(
            f"SigningConfig.accept_unsigned names {unknown}: expected MAVLink "
            "message names of the common dialect, e.g. 'RADIO_STATUS'"
        )
    allowed = frozenset(_PYMAVLINK_CLASSES[n].id for n in config.accept_unsigned)
    mav.signing.secret_key = config.key
    mav.signing.link_id = config.link_id
    mav.signing.sign_outgoing = config.sign_outgoing
    mav.signing.timestamp = signing_timestamp(time.time())
    mav.signing.allow_unsigned_callback = lambda _mav, msg_id: msg_id in allowed


def _extensions(name: str) -> tuple[_Extension, ...]:
    return _EXTRA_EXTENSIONS.get(name, ())


def _pack(
    mav: mavlink2.MAVLink,
    pmsg: mavlink2.MAVLink_message,
    extras: list[tuple[_Extension, object]],
) -> bytes:
    """Pack a numeric message plus extension fields the dialect lacks."""
    values: list[object] = []
    for name in pmsg.ordered_fieldnames:
        value = getattr(pmsg, name)
        values.extend(value if isinstance(value, list | tuple) else [value])
    payload = bytearray(pmsg.unpacker.pack(*values))
    for ext, value in extras:
        payload = payload.ljust(ext.offset, b"\0")
        payload[ext.offset : ext.offset + ext.layout.size] = ext.layout.pack(*value)
    # _pack is what every generated pack() calls: header, CRC, trim, signature.
    # It is private and pymavlink has no public equivalent, hence the <2.5
    # bound on pymavlink in pyproject.toml.
    return pmsg._pack(mav, pmsg.crc_extra, bytes(payload))  # noqa: SLF001 (pinned <2.5)


def _to_dataclass(pmsg: mavlink2.MAVLink_message, frame: bytes) -> Message | Unknown:
    """Map a decoded pymavlink message to its dataclass."""
    name = pmsg.get_type()
    cls = MESSAGE_TYPES.get(name)
    if cls is None:
        return Unknown(pmsg.get_msgId(), name)
    wire = {field: getattr(pmsg, field) for field in pmsg.get_fieldnames()}
    payload = _payload(frame)
    for ext in _extensions(name):
        end = ext.offset + ext.layout.size
        wire[ext.name] = ext.layout.unpack_from(payload.ljust(end, b"\0"), ext.offset)
    return cls.from_wire(wire)


def _payload(frame: bytes) -> bytes:
    """The payload bytes of a frame (pymavlink's get_payload() is off by 4 in v2)."""
    start = _HEADER_LEN[frame[0]]
    return frame[start : start + frame[1]]


def _next_magic(data: bytes, start: int) -> int:
    """Index of the next start marker at or after ``start`` (len if none)."""
    found = (data.find(marker, start) for marker in (b"\xfd", b"\xfe"))
    return min((i for i in found if i >= 0), default=len(data))


def _frame_size(data: bytes, start: int) -> int | None:
    """Total size of the frame starting at ``start``, or None if unknowable."""
    if start + 3 > len(data) or data[start] not in _HEADER_LEN:
        return None
    size = _HEADER_LEN[data[start]] + data[start + 1] + _CRC_LEN
    if data[start] == _MAGIC_V2 and data[start + 2] & _IFLAG_SIGNED:
        size += _SIGNATURE_LEN
    return size


def _msg_id(frame: bytes) -> int:
    if frame[0] == _MAGIC_V1:
        return frame[5]
    return frame[7] | frame[8] << 8 | frame[9] << 16


def _is_signed(frame: bytes) -> bool:
    return frame[0] == _MAGIC_V2 and bool(frame[2] & _IFLAG_SIGNED)


def _reason(
    error: str, frame: bytes, streams: Mapping[tuple[int, int, int], int], own: int
) -> str:
    """Classify a pymavlink MAVError for one frame."""
    if error.startswith("invalid MAVLink CRC"):
        return "bad_crc"
    if not error.startswith("Invalid signature"):
        return "malformed"
    if not _is_signed(frame):
        return "unsigned"
    link_id = frame[-13]
    timestamp = int.from_bytes(frame[-12:-6], "little")
    last = streams.get((link_id, frame[5], frame[6]))
    if last is not None and timestamp <= last:
        return "old_timestamp"
    if last is None and timestamp + _NEW_STREAM_WINDOW < own:
        return "old_timestamp"
    return "bad_signature"
