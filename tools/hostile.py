"""Hostile datagrams for fuzzing a MAVLink endpoint (tests and tools only).

Not part of the product: the tools import it as ``hostile`` (``tools/`` is
their ``sys.path[0]``) and so do the tests (pytest's ``pythonpath``).

`HostileDatagrams` makes, from a seeded generator, every kind of bad input
a UDP MAVLink port must survive, in equal shares (``KINDS``):

- ``random``: random bytes of random length (0..300), sometimes starting
  with a start marker;
- ``truncated``: a valid frame cut short;
- ``bad_crc``: a valid frame with one payload or CRC byte changed;
- ``mavlink1``: valid MAVLink 1 frames of telemetry with hostile fields;
- ``unknown``: valid frames of ids the dialect lacks and of dialect
  messages nobody handles;
- ``bad_fields``: telemetry and ODOMETRY *from the target system* with
  NaN, inf or out-of-range fields, or stamps far from the vehicle's time;
- ``other_system``: believable telemetry and heartbeats from other system
  ids (a HEARTBEAT of another vehicle in HOLD, disarmed);
- ``other_component``: HEARTBEATs and status texts of the target system
  from components that are not its autopilot.

None of them is a *believable* message of the target vehicle's autopilot:
those would be spoofing, which only signing (`protocol.signing`) can stop.
Frames are built with pymavlink directly (the dataclasses refuse NaN).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from types import ModuleType

import numpy as np
from pymavlink.dialects.v10 import common as mavlink1
from pymavlink.dialects.v20 import common as mavlink2

from protocol.enums import (
    EstimatorType,
    MavAutopilot,
    MavComponent,
    MavFrame,
    MavSeverity,
    MavType,
)
from protocol.modes import (
    BaseMode,
    MavState,
    Px4AutoSubMode,
    Px4MainMode,
    px4_custom_mode,
)

KINDS = (
    "random",
    "truncated",
    "bad_crc",
    "mavlink1",
    "unknown",
    "bad_fields",
    "other_system",
    "other_component",
)
_BAD_FLOATS = (math.nan, math.inf, -math.inf, 1e30, -1e30)
_UNKNOWN_IDS = (300, 9000, 12_345, 0xFFFFFF)  # not in the common dialect
_AUTOPILOT = MavComponent.AUTOPILOT
_MOCAP = MavComponent.VISUAL_INERTIAL_ODOMETRY
_OTHER_COMPONENTS = (
    MavComponent.ALL,
    mavlink2.MAV_COMP_ID_USER26,
    MavComponent.MISSION_PLANNER,
    _MOCAP,
    mavlink2.MAV_COMP_ID_SYSTEM_CONTROL,
)
"""Components of the target system that are not its autopilot."""
_MAVLINK_VERSION = 3  # HEARTBEAT.mavlink_version
_LOITER = px4_custom_mode(Px4MainMode.AUTO, Px4AutoSubMode.LOITER)


def _heartbeat(
    dialect: ModuleType, base_mode: int = 0, custom_mode: int = 0
) -> mavlink1.MAVLink_message | mavlink2.MAVLink_message:
    """A standby PX4 quadrotor's HEARTBEAT in ``dialect`` (mavlink1 or mavlink2)."""
    return dialect.MAVLink_heartbeat_message(
        MavType.QUADROTOR, MavAutopilot.PX4, base_mode, custom_mode,
        MavState.STANDBY, _MAVLINK_VERSION,
    )  # fmt: skip


class HostileDatagrams:
    """A seeded source of hostile datagrams aimed at one target system."""

    def __init__(
        self,
        target_sysid: int = 1,
        seed: int = 0,
        vehicle_time_s: Callable[[], float] | None = None,
    ) -> None:
        """Prepare.

        Args:
            target_sysid: The vehicle the bad frames pretend to come from.
            seed: Seed of the generator (same seed, same datagrams).
            vehicle_time_s: The vehicle's time now, s (stamps near it make a
                frame pass the time check, so its fields are what is tested);
                None: 0.
        """
        self.target_sysid = target_sysid
        self.rng = np.random.default_rng(seed)
        self._now = vehicle_time_s or (lambda: 0.0)
        self._mav2 = mavlink2.MAVLink(None, target_sysid, _AUTOPILOT)
        self._mav1 = mavlink1.MAVLink(None, target_sysid, _AUTOPILOT)
        self.sent = dict.fromkeys(KINDS, 0)

    def next(self) -> bytes:
        """One datagram of a random kind (counted in ``sent``)."""
        kind = KINDS[int(self.rng.integers(len(KINDS)))]
        self.sent[kind] += 1
        return getattr(self, f"_{kind}")()

    # ---- the kinds ------------------------------------------------------

    def _random(self) -> bytes:
        data = bytearray(self.rng.bytes(int(self.rng.integers(0, 300))))
        if data and self.rng.random() < 0.5:
            data[0] = int(self.rng.choice([0xFD, 0xFE]))
        return bytes(data)

    def _truncated(self) -> bytes:
        frame = self._frame(self._telemetry(good=True), self.target_sysid, _AUTOPILOT)
        return frame[: int(self.rng.integers(1, len(frame)))]

    def _bad_crc(self) -> bytes:
        frame = bytearray(
            self._frame(self._telemetry(good=True), self.target_sysid, _AUTOPILOT)
        )
        i = int(self.rng.integers(10, len(frame)))
        frame[i] ^= int(self.rng.integers(1, 256))
        return bytes(frame)

    def _mavlink1(self) -> bytes:
        self._mav1.srcSystem, self._mav1.srcComponent = self.target_sysid, _AUTOPILOT
        stamp, bad = self._stamp_ms(), self._bad()
        msg = mavlink1.MAVLink_attitude_message(stamp, bad, bad, bad, 0.0, 0.0, 0.0)
        if self.rng.random() < 0.5:  # a stranger's v1 heartbeat
            self._mav1.srcSystem = self._other_sysid()
            msg = _heartbeat(mavlink1)
        return msg.pack(self._mav1)

    def _unknown(self) -> bytes:
        if self.rng.random() < 0.5:
            msg = mavlink2.MAVLink_gps_raw_int_message(
                0, 3, 1, 2, 3, 4, 5, 6, 7, int(self.rng.integers(0, 30))
            )
            return self._frame(msg, self.target_sysid, _AUTOPILOT)
        frame = bytearray(
            self._frame(self._telemetry(good=True), self.target_sysid, _AUTOPILOT)
        )
        msg_id = int(self.rng.choice(_UNKNOWN_IDS))
        frame[7:10] = msg_id.to_bytes(3, "little")
        return bytes(frame)

    def _bad_fields(self) -> bytes:
        return self._frame(self._telemetry(good=False), self.target_sysid,
                           self._component_of_last)  # fmt: skip

    def _other_system(self) -> bytes:
        sysid = self._other_sysid()
        if self.rng.random() < 0.5:  # another vehicle, in AUTO.LOITER, disarmed
            msg = _heartbeat(mavlink2, BaseMode.CUSTOM_MODE_ENABLED, _LOITER)
            return self._frame(msg, sysid, _AUTOPILOT)
        return self._frame(self._telemetry(good=True), sysid, self._component_of_last)

    def _other_component(self) -> bytes:
        compid = int(self.rng.choice(_OTHER_COMPONENTS))
        if self.rng.random() < 0.5:
            msg = _heartbeat(mavlink2)
        else:
            text = bytes(self.rng.integers(32, 127, 50, dtype=np.uint8)).decode()
            msg = mavlink2.MAVLink_statustext_message(
                MavSeverity.CRITICAL, text.encode()
            )
        return self._frame(msg, self.target_sysid, compid)

    # ---- pieces -----------------------------------------------------------

    def _frame(self, msg: mavlink2.MAVLink_message, sysid: int, compid: int) -> bytes:
        self._mav2.srcSystem, self._mav2.srcComponent = sysid, compid
        self._mav2.seq = int(self.rng.integers(256))
        return bytes(msg.pack(self._mav2, force_mavlink1=False))

    def _other_sysid(self) -> int:
        sysid = int(self.rng.integers(1, 256))
        return sysid if sysid != self.target_sysid else sysid % 255 + 1

    def _bad(self) -> float:
        return float(self.rng.choice(_BAD_FLOATS))

    def _stamp_ms(self) -> int:
        """Near the vehicle's time, or anywhere in uint32 (a time jump)."""
        if self.rng.random() < 0.5:
            return int(self.rng.integers(0, 2**32))
        return max(0, int(1e3 * self._now()))

    def _telemetry(self, good: bool) -> mavlink2.MAVLink_message:
        """ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED or ODOMETRY.

        ``good``: believable fields and a near stamp; else at least one
        field bad (non-finite or out of range) or a far stamp.
        """
        r = self.rng
        kind = int(r.integers(4))
        near = max(0, int(1e3 * self._now()))
        far = not good and r.random() < 0.5
        stamp = int(r.integers(0, 2**32)) if far else near
        v = np.zeros(7) if good else r.normal(0, 1, 7)
        if not good and not far:  # the stamp is fine, a checked field is not
            v[int(r.integers(3))] = self._bad()
        self._component_of_last = _AUTOPILOT
        if kind == 0:
            return mavlink2.MAVLink_attitude_message(stamp, *v[:6])
        if kind == 1:
            q = (1.0, 0.0, 0.0, 0.0) if good else tuple(v[:4])
            return mavlink2.MAVLink_attitude_quaternion_message(stamp, *q, 0, 0, 0)
        if kind == 2:
            return mavlink2.MAVLink_local_position_ned_message(stamp, *v[:6])
        self._component_of_last = _MOCAP
        nan = math.nan
        return mavlink2.MAVLink_odometry_message(
            1000 * stamp, MavFrame.LOCAL_NED, MavFrame.BODY_FRD, *v[:3],
            (nan, nan, nan, nan), nan, nan, nan, nan, nan, nan, [nan] * 21,
            [nan] * 21, 0, EstimatorType.MOCAP, 100,
        )  # fmt: skip

    _component_of_last = _AUTOPILOT
