"""MAVLink 2 message signing: the configuration and the key file.

Signing authenticates frames (SHA-256 over the key and the frame, truncated
to 6 bytes, plus a 48-bit timestamp in 10 µs units since 2015-01-01 00:00 UTC
that must grow per stream); it does not encrypt. ``protocol.codec.Codec``
applies a ``SigningConfig`` through pymavlink's ``MAVLink.signing`` state.

A key file holds the 32-byte key as 64 hexadecimal characters (a trailing
newline is fine) and must be private to its owner (mode 0600). Create one
with either of::

    python -c "from protocol.signing import write_signing_key; write_signing_key('key.hex')"
    openssl rand -hex 32 > key.hex; chmod 600 key.hex

Both ends of a link load the same file with ``load_signing_key(path)``.
MAVSDK cannot sign (mavlink/MAVSDK#1060): a vehicle that requires signing is
unusable from MAVSDK.
"""  # noqa: E501 (the one-line command above)

import os
import secrets
import stat
import string
from dataclasses import dataclass, field
from pathlib import Path

from protocol.errors import ProtocolError, SigningKeyError

KEY_LEN = 32
"""Length of a MAVLink 2 signing key [bytes]."""

SIGNING_EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01 00:00:00 UTC, the zero of signing timestamps [s since 1970]."""

_HEX_DIGITS = frozenset(string.hexdigits)


@dataclass(frozen=True)
class SigningConfig:
    """How one link signs and checks MAVLink 2 frames.

    Attributes:
        key: The 32-byte secret key (left out of ``repr``).
        link_id: Link id written into outgoing signatures, 0..255; one per
            physical link of a system.
        sign_outgoing: Sign every frame this side sends.
        accept_unsigned: MAVLink message names (e.g. ``"RADIO_STATUS"``)
            accepted without a valid signature; everything else must be
            signed with ``key``.
    """

    key: bytes = field(repr=False)
    link_id: int = 0
    sign_outgoing: bool = True
    accept_unsigned: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        if not isinstance(self.key, bytes) or len(self.key) != KEY_LEN:
            size = len(self.key) if isinstance(self.key, bytes) else type(self.key)
            raise ProtocolError(f"SigningConfig.key: {size} bytes, expected {KEY_LEN}")
        if not 0 <= self.link_id <= 255:
            raise ProtocolError(
                f"SigningConfig.link_id = {self.link_id}, expected 0..255"
            )
        object.__setattr__(self, "accept_unsigned", frozenset(self.accept_unsigned))


def signing_timestamp(unix_time_s: float) -> int:
    """Convert a UNIX time to a MAVLink 2 signing timestamp.

    Args:
        unix_time_s: Seconds since 1970-01-01 UTC.

    Returns:
        10 µs units since 2015-01-01 00:00 UTC (0 before that date).
    """
    return max(0, int((unix_time_s - SIGNING_EPOCH_UNIX_S) * 100_000))


def load_signing_key(path: str | os.PathLike[str]) -> bytes:
    """Read a signing key file (64 hex characters, mode 0600).

    Args:
        path: The key file.

    Returns:
        The 32-byte key.

    Raises:
        SigningKeyError: The file is missing or unreadable, readable or
            writable by group or others, or does not hold exactly 64 hex
            characters (trailing whitespace allowed).
    """
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
        text = Path(path).read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise SigningKeyError(path, f"cannot read it ({exc})") from exc
    if mode & 0o077:
        raise SigningKeyError(
            path,
            f"mode {mode:04o} lets group or others access the key, expected 0600; "
            f"run chmod 600 {path}",
        )
    digits = text.rstrip()
    if len(digits) != 2 * KEY_LEN:
        raise SigningKeyError(
            path,
            f"holds {len(digits)} characters, expected {2 * KEY_LEN} hex characters "
            f"({KEY_LEN} bytes)",
        )
    bad = sorted(set(digits) - _HEX_DIGITS)
    if bad:
        raise SigningKeyError(
            path, f"contains non-hex characters {''.join(bad)!r}, expected 0-9a-f"
        )
    return bytes.fromhex(digits)


def write_signing_key(path: str | os.PathLike[str]) -> bytes:
    """Create a new random key file with mode 0600.

    Args:
        path: The key file to create; it must not exist yet.

    Returns:
        The new 32-byte key.

    Raises:
        SigningKeyError: The file exists or cannot be created.
    """
    key = secrets.token_bytes(KEY_LEN)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError as exc:
        raise SigningKeyError(path, "exists already; remove it first") from exc
    except OSError as exc:
        raise SigningKeyError(path, f"cannot create it ({exc})") from exc
    with os.fdopen(fd, "w", encoding="ascii") as file:
        os.fchmod(fd, 0o600)
        file.write(key.hex() + "\n")
    return key
