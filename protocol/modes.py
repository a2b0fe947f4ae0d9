"""PX4-style flight modes and the HEARTBEAT fields that carry them.

A PX4 vehicle reports its mode in ``HEARTBEAT.custom_mode`` as
``main_mode << 16 | sub_mode << 24`` (the low 16 bits are reserved and 0;
mavlink.md §3), and ``base_mode`` must include ``CUSTOM_MODE_ENABLED`` for
ground stations to read it. The sub-mode is used only with AUTO here; PX4's
later POSCTL sub-modes (orbit, slow) and main modes 9 and up are not part of
this project's vocabulary and are rejected.

The numbers of `BaseMode`, `MavState` and `LandedState` are MAVLink's
``MAV_MODE_FLAG``, ``MAV_STATE`` and ``MAV_LANDED_STATE``, read from
pymavlink's generated ``common`` dialect as in `protocol.enums`; PX4's mode
numbers are not in ``common.xml`` and are written here.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

from pymavlink.dialects.v20 import common as _mav


class Px4MainMode(IntEnum):
    """PX4 main mode, bits 16..23 of ``custom_mode``."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7
    RATTITUDE = 8


class Px4AutoSubMode(IntEnum):
    """PX4 AUTO sub-mode, bits 24..31 of ``custom_mode`` (LOITER is "Hold")."""

    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


class BaseMode(IntFlag):
    """``MAV_MODE_FLAG`` bits of ``HEARTBEAT.base_mode``."""

    CUSTOM_MODE_ENABLED = _mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    TEST = _mav.MAV_MODE_FLAG_TEST_ENABLED
    AUTO = _mav.MAV_MODE_FLAG_AUTO_ENABLED
    GUIDED = _mav.MAV_MODE_FLAG_GUIDED_ENABLED
    STABILIZE = _mav.MAV_MODE_FLAG_STABILIZE_ENABLED
    HIL = _mav.MAV_MODE_FLAG_HIL_ENABLED
    MANUAL_INPUT = _mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    SAFETY_ARMED = _mav.MAV_MODE_FLAG_SAFETY_ARMED


class MavState(IntEnum):
    """``MAV_STATE``, ``HEARTBEAT.system_status``."""

    UNINIT = _mav.MAV_STATE_UNINIT
    BOOT = _mav.MAV_STATE_BOOT
    CALIBRATING = _mav.MAV_STATE_CALIBRATING
    STANDBY = _mav.MAV_STATE_STANDBY
    ACTIVE = _mav.MAV_STATE_ACTIVE
    CRITICAL = _mav.MAV_STATE_CRITICAL
    EMERGENCY = _mav.MAV_STATE_EMERGENCY
    POWEROFF = _mav.MAV_STATE_POWEROFF
    FLIGHT_TERMINATION = _mav.MAV_STATE_FLIGHT_TERMINATION


class LandedState(IntEnum):
    """``MAV_LANDED_STATE``, ``EXTENDED_SYS_STATE.landed_state``."""

    UNDEFINED = _mav.MAV_LANDED_STATE_UNDEFINED
    ON_GROUND = _mav.MAV_LANDED_STATE_ON_GROUND
    IN_AIR = _mav.MAV_LANDED_STATE_IN_AIR
    TAKEOFF = _mav.MAV_LANDED_STATE_TAKEOFF
    LANDING = _mav.MAV_LANDED_STATE_LANDING


_BASE_MODE_OF: dict[Px4MainMode, BaseMode] = {
    Px4MainMode.MANUAL: BaseMode.MANUAL_INPUT | BaseMode.STABILIZE,
    Px4MainMode.ALTCTL: BaseMode.MANUAL_INPUT | BaseMode.STABILIZE,
    Px4MainMode.POSCTL: BaseMode.MANUAL_INPUT | BaseMode.STABILIZE,
    Px4MainMode.STABILIZED: BaseMode.MANUAL_INPUT | BaseMode.STABILIZE,
    Px4MainMode.ACRO: BaseMode.MANUAL_INPUT,
    Px4MainMode.RATTITUDE: BaseMode.MANUAL_INPUT,
    Px4MainMode.AUTO: BaseMode.AUTO | BaseMode.GUIDED | BaseMode.STABILIZE,
    Px4MainMode.OFFBOARD: BaseMode.AUTO | BaseMode.GUIDED | BaseMode.STABILIZE,
}
"""Mode flags per main mode, as PX4 reports them for a multicopter."""


def _main_mode(main: int) -> Px4MainMode:
    """Return ``main`` as a `Px4MainMode`.

    Raises:
        ValueError: If it is not one.
    """
    try:
        return Px4MainMode(main)
    except ValueError:
        raise ValueError(f"unknown PX4 main mode {main}") from None


def _check_mode(main: int, sub: int) -> tuple[Px4MainMode, int]:
    """Validate a (main, sub) pair; return it typed.

    Raises:
        ValueError: If either is unknown or ``sub`` does not fit ``main``.
    """
    main_mode = _main_mode(main)
    if main_mode is not Px4MainMode.AUTO:
        if sub != 0:
            raise ValueError(f"PX4 main mode {main_mode.name} has no sub-mode {sub}")
        return main_mode, 0
    try:
        return main_mode, Px4AutoSubMode(sub)
    except ValueError:
        raise ValueError(f"unknown PX4 AUTO sub-mode {sub}") from None


def px4_custom_mode(main: int, sub: int = 0) -> int:
    """``HEARTBEAT.custom_mode`` of a PX4 mode: ``main << 16 | sub << 24``.

    Args:
        main: A `Px4MainMode`.
        sub: A `Px4AutoSubMode` when ``main`` is AUTO, else 0.

    Returns:
        The uint32 custom mode, e.g. 393216 for OFFBOARD and 50593792 for
        AUTO.LOITER.

    Raises:
        ValueError: If the mode is unknown, AUTO has no sub-mode, or another
            main mode has one.
    """
    main_mode, sub_mode = _check_mode(main, sub)
    return main_mode << 16 | sub_mode << 24


def px4_mode_from_custom(custom_mode: int) -> tuple[Px4MainMode, int]:
    """Split a PX4 ``custom_mode`` into its main and sub mode.

    Args:
        custom_mode: ``HEARTBEAT.custom_mode``, uint32.

    Returns:
        ``(main, sub)``: sub is a `Px4AutoSubMode` for AUTO and 0 otherwise.

    Raises:
        ValueError: If it is not a uint32, the reserved low 16 bits are set, or
            the main or sub mode is unknown.
    """
    if not 0 <= custom_mode <= 0xFFFFFFFF or custom_mode & 0xFFFF:
        raise ValueError(f"not a PX4 custom_mode: {custom_mode:#x}")
    return _check_mode((custom_mode >> 16) & 0xFF, custom_mode >> 24)


def mode_name(custom_mode: int) -> str:
    """Name of a PX4 mode as QGroundControl spells it.

    Args:
        custom_mode: ``HEARTBEAT.custom_mode``, uint32.

    Returns:
        The main mode's name, or ``"AUTO.<SUB>"`` for AUTO: ``"OFFBOARD"``,
        ``"POSCTL"``, ``"AUTO.LOITER"``, ``"AUTO.LAND"``, ...

    Raises:
        ValueError: As `px4_mode_from_custom`.
    """
    main, sub = px4_mode_from_custom(custom_mode)
    if main is Px4MainMode.AUTO:
        return f"AUTO.{Px4AutoSubMode(sub).name}"
    return main.name


def base_mode_for(main: int, armed: bool) -> int:
    """``HEARTBEAT.base_mode`` a PX4 multicopter reports in a main mode.

    Always ``CUSTOM_MODE_ENABLED``, plus (as PX4 and pymavlink's ``px4_map``):

    - MANUAL, ALTCTL, POSCTL, STABILIZED: ``MANUAL_INPUT | STABILIZE`` (81);
    - ACRO, RATTITUDE: ``MANUAL_INPUT`` (65);
    - AUTO, OFFBOARD: ``AUTO | GUIDED | STABILIZE`` (29);

    and ``SAFETY_ARMED`` (+128) exactly when armed.

    Args:
        main: A `Px4MainMode`.
        armed: Whether the motors are armed.

    Returns:
        The base mode bits as an int.

    Raises:
        ValueError: If ``main`` is unknown.
    """
    flags = BaseMode.CUSTOM_MODE_ENABLED | _BASE_MODE_OF[_main_mode(main)]
    if armed:
        flags |= BaseMode.SAFETY_ARMED
    return int(flags)
