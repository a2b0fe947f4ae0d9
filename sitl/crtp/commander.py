"""Ports 3 and 7: setpoints into the vehicle's commander, the MAVLink bridge's path.

3:0, the legacy RPYT setpoint (crtp.md §6), 14 bytes ``<fffH``, is
decoded into `sitl.firmware.commander.LegacySetpoint` field for field as
the firmware receives it (roll deg; pitch deg, the firmware's legacy
pitch, > 0 nose up, which is cflib's user pitch negated; yaw rate deg/s,
clockwise > 0; thrust counts) and given to the vehicle with
``Vehicle.set_setpoint``: the very call `sitl.px4.setpoint_bridge`'s
packets take. So the thrust lock (released by a thrust-0 packet), thrust
< 1000 = motors off, the 60000 cap and the watchdog (0.5 s level-out, 2 s
cut and lock) are the firmware model's, one mapping, not two.

Refused before anything reaches the commander: a payload of another
length (``crtp_malformed``) and a NaN or infinite field
(``crtp_setpoint``).

7:0 generic setpoints: only type 0 (stop, cflib's
``send_stop_setpoint``), given as a zero legacy setpoint: thrust 0,
motors off. (The firmware's stop does not release the thrust lock; the
emulator's commander takes legacy packets only, so here it does.) 7:1
``[0, u32 ms]`` (notify setpoint stop) is accepted and changes nothing:
there is no high-level commander to hand over to. Other setpoint types
(position, velocity, hover, ...) are not served (``crtp_unsupported``).
"""

from __future__ import annotations

import math

from protocol.crtp.errors import CrtpError
from protocol.crtp.packet import CrtpPacket
from protocol.crtp.payloads import decode_rpyt
from protocol.crtp.ports import CommanderChannel, GenericChannel, GenericSetpoint
from sitl.firmware.commander import LegacySetpoint
from sitl.vehicle import Vehicle

NOTIFY_STOP_LENGTH = 5
"""7:1 ``[0, u32 ms]``."""
STOP = LegacySetpoint(0.0, 0.0, 0.0, 0)


def legacy_setpoint_from_crtp(payload: bytes) -> LegacySetpoint:
    """The 3:0 payload as the firmware's legacy setpoint.

    Raises:
        CrtpError: ``crtp_malformed`` (length), ``crtp_setpoint`` (a
            non-finite field, named).
    """
    sp = decode_rpyt(payload)
    fields = {"roll": sp.roll_deg, "pitch": sp.pitch_deg, "yaw rate": sp.yaw_rate_deg_s}
    for name, value in fields.items():
        if not math.isfinite(value):
            raise CrtpError(
                "crtp_setpoint", f"setpoint {name} = {value}: expected finite"
            )
    return LegacySetpoint(sp.roll_deg, sp.pitch_deg, sp.yaw_rate_deg_s, sp.thrust)


def handle_commander(vehicle: Vehicle, pk: CrtpPacket) -> list[CrtpPacket]:
    """A legacy setpoint (3:0) to the vehicle; no reply.

    Raises:
        CrtpError: as `legacy_setpoint_from_crtp`; ``crtp_unknown_channel``.
    """
    if pk.channel != CommanderChannel.RPYT:
        raise CrtpError(
            "crtp_unknown_channel", f"commander channel {pk.channel}: expected 0"
        )
    vehicle.set_setpoint(legacy_setpoint_from_crtp(pk.payload))
    return []


def handle_generic(vehicle: Vehicle, pk: CrtpPacket) -> list[CrtpPacket]:
    """A generic setpoint (7:0 stop) or meta command (7:1); no reply.

    Raises:
        CrtpError: ``crtp_unsupported`` (other setpoint types, channels),
            ``crtp_malformed``.
    """
    p = pk.payload
    if pk.channel == GenericChannel.SETPOINT and p == bytes([GenericSetpoint.STOP]):
        vehicle.set_setpoint(STOP)
        return []
    if pk.channel == GenericChannel.META and len(p) == NOTIFY_STOP_LENGTH and not p[0]:
        return []
    if pk.channel in (GenericChannel.SETPOINT, GenericChannel.META) and not p:
        raise CrtpError("crtp_malformed", f"generic channel {pk.channel}: empty")
    kind = p[0] if p else None
    raise CrtpError(
        "crtp_unsupported",
        f"generic commander {pk.channel}:{kind} ({len(p)} bytes): only stop is served",
    )
