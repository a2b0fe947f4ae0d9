"""CRTP numbers by name: ports, channels, commands, status codes.

From cflib 0.1.34 (``crtp/crtpstack.py``, ``crazyflie/*.py``) and the
firmware (``crtp.h``, ``log.c``, ``param_logic.c``), as ``shared/notes/
crtp.md`` §2-§8 list them.
"""

from __future__ import annotations

import enum

PROTOCOL_VERSION = 12
"""What current firmware reports (``crtp.h``); cflib switches on it (TOC v2, ...)."""
LINK_SOURCE_MAGIC = b"Bitcraze Crazyflie"
"""The link-source reply (15:1), padded with NULs to 30 bytes."""
LINK_SOURCE_LENGTH = 30
"""Bytes of the link-source reply payload."""


class Port(enum.IntEnum):
    """CRTP ports (``CRTPPort``)."""

    CONSOLE = 0
    PARAM = 2
    COMMANDER = 3
    MEM = 4
    LOGGING = 5
    LOCALIZATION = 6
    COMMANDER_GENERIC = 7
    SETPOINT_HL = 8
    SUPERVISOR = 9
    PLATFORM = 13
    LINKCTRL = 15


class LinkChannel(enum.IntEnum):
    """Port 15 (LINKCTRL) channels."""

    ECHO = 0
    SOURCE = 1
    SINK = 2
    NULL = 3


class PlatformChannel(enum.IntEnum):
    """Port 13 (PLATFORM) channels."""

    COMMAND = 0
    VERSION = 1
    APP = 2


class VersionCommand(enum.IntEnum):
    """Byte 0 of a 13:1 request."""

    PROTOCOL = 0
    FIRMWARE = 1
    DEVICE_TYPE = 2


class TocChannel(enum.IntEnum):
    """Channels of the log (5) and param (2) ports; shared channel 0 is the TOC."""

    TOC = 0


class TocCommand(enum.IntEnum):
    """Byte 0 of a TOC request (v2; v1's 0 and 1 are gone from the firmware)."""

    ITEM_V2 = 2
    INFO_V2 = 3


class LogChannel(enum.IntEnum):
    """Port 5 (LOGGING) channels."""

    TOC = 0
    CONTROL = 1
    DATA = 2


class LogCommand(enum.IntEnum):
    """Byte 0 of a log control request (5:1)."""

    DELETE = 2
    START = 3
    STOP = 4
    RESET = 5
    CREATE_V2 = 6
    APPEND_V2 = 7
    START_V2 = 8


class ParamChannel(enum.IntEnum):
    """Port 2 (PARAM) channels."""

    TOC = 0
    READ = 1
    WRITE = 2
    MISC = 3


class ParamMisc(enum.IntEnum):
    """Byte 0 of a param misc packet (2:3)."""

    SET_BY_NAME = 0
    VALUE_UPDATED = 1


class MemChannel(enum.IntEnum):
    """Port 4 (MEM) channels."""

    INFO = 0
    READ = 1
    WRITE = 2


class MemCommand(enum.IntEnum):
    """Byte 0 of a memory info request (4:0)."""

    DETAILS = 2
    COUNT = 1


class LocalizationChannel(enum.IntEnum):
    """Port 6 (LOCALIZATION) channels."""

    EXT_POSITION = 0
    GENERIC = 1
    EXT_POSITION_PACKED = 2


class LocalizationType(enum.IntEnum):
    """Byte 0 of a 6:1 packet (the ones the emulator knows)."""

    EXT_POSE = 8
    EXT_POSE_PACKED = 9


class CommanderChannel(enum.IntEnum):
    """Port 3 (COMMANDER) channels."""

    RPYT = 0


class GenericChannel(enum.IntEnum):
    """Port 7 (COMMANDER_GENERIC) channels."""

    SETPOINT = 0
    META = 1


class GenericSetpoint(enum.IntEnum):
    """Byte 0 of a 7:0 setpoint (the one the emulator serves)."""

    STOP = 0


class Errno(enum.IntEnum):
    """Status codes of the firmware's replies (errno values)."""

    OK = 0
    ENOENT = 2
    E2BIG = 7
    ENOEXEC = 8
    ENOMEM = 12
    EACCES = 13
    EEXIST = 17
    EINVAL = 22
