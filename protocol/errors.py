"""The exceptions of the MAVLink layer.

Every message names the offending value and what was expected, so a failure
read in a log says what to fix. Third-party failures (``struct.error`` from
pymavlink, ``OSError`` from sockets and files) are wrapped with ``from exc``
so the original stays attached.
"""


class ProtocolError(Exception):
    """A value cannot cross the MAVLink boundary (bad message, URL, state)."""


class DecodeError(ProtocolError):
    """A byte string is not an acceptable MAVLink frame.

    Attributes:
        reason: Short machine-readable reason, e.g. ``"bad_crc"``; the same
            keys as ``Codec.rejected``.
        data: The offending bytes, kept as evidence.
    """

    def __init__(self, reason: str, data: bytes, detail: str = "") -> None:
        self.reason = reason
        self.data = bytes(data)
        head = self.data[:16].hex()
        more = "..." if len(self.data) > 16 else ""
        text = f"rejected {len(self.data)} bytes ({head}{more}): {reason}"
        super().__init__(f"{text} ({detail})" if detail else text)


class LinkTimeout(ProtocolError):
    """An expected message did not arrive before its deadline.

    Attributes:
        waiting_for: What was awaited, e.g. ``"HEARTBEAT from sysid 1"``.
        timeout_s: The deadline that passed [s].
    """

    def __init__(self, waiting_for: str, timeout_s: float) -> None:
        self.waiting_for = waiting_for
        self.timeout_s = timeout_s
        super().__init__(f"no {waiting_for} within {timeout_s:g} s")


class SigningKeyError(ProtocolError):
    """A MAVLink 2 signing key file is missing, malformed or too open.

    Attributes:
        path: The key file.
        problem: What is wrong with it and how to fix it.
    """

    def __init__(self, path: object, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"signing key file {self.path}: {problem}")
