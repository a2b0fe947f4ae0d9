"""The one exception of the CRTP layer.

Its message names the field, the value and what was expected; its
``reason`` is a short machine-readable key, the one the emulator counts
its rejections by (``crtp_oversize``, ``crtp_malformed``, ...).
"""


class CrtpError(ValueError):
    """Bytes or values that cannot cross the CRTP boundary.

    Attributes:
        reason: Short machine-readable reason, e.g. ``"crtp_oversize"``.
    """

    def __init__(self, reason: str, text: str) -> None:
        self.reason = reason
        super().__init__(text)
