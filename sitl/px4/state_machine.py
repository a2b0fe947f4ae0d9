"""Arming, flight modes and the offboard-loss failsafe, as PX4 reports them.

A pure state machine driven by vehicle time (s): the server feeds it
commands, setpoint arrivals and the vehicle's landed state, and reads the
mode it reports. Rules (PX4's, from ``shared/notes/mavlink.md`` §2-§4):

- Arming is refused in the air, when the vehicle has crashed or its
  motors are locked, and in OFFBOARD without a live setpoint stream.
  Disarming in the air needs the force magic number 21196.
- OFFBOARD is accepted only while setpoints arrive: the newest one must be
  younger than ``offboard_loss_s``; otherwise TEMPORARILY_REJECTED.
- In OFFBOARD, no setpoint for ``offboard_loss_s`` is the offboard-loss
  failsafe: the mode becomes AUTO.LAND (a controlled descent) and stays
  there until a new mode is requested; the vehicle disarms itself
  ``disarm_after_land_s`` after touching down.
- Armed on the ground without taking off for ``disarm_preflight_s``:
  automatic disarm (PX4's COM_DISARM_PRFLT).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from protocol.enums import MavResult

FORCE_MAGIC = 21196.0
"""MAV_CMD_COMPONENT_ARM_DISARM param2 that forces the request."""


class Mode(enum.Enum):
    """The PX4 navigation states the emulator implements."""

    HOLD = "AUTO.LOITER"
    """Idle on the ground; hover in place (internal controller) in the air."""
    LAND = "AUTO.LAND"
    """Controlled descent at the current horizontal position, then disarm."""
    OFFBOARD = "OFFBOARD"
    """Attitude targets from the MAVLink link drive the Crazyflie commander."""


@dataclass(frozen=True)
class FailsafeConfig:
    """Timeouts, s (PX4 parameter names in brackets)."""

    offboard_loss_s: float = 0.4
    """[COM_OF_LOSS_T] just inside the Crazyflie's 0.5 s commander level-out,
    so the controlled descent takes over before the firmware's watchdog."""
    disarm_after_land_s: float = 2.0
    """[COM_DISARM_LAND]"""
    disarm_preflight_s: float = 10.0
    """[COM_DISARM_PRFLT]"""


@dataclass(frozen=True)
class Verdict:
    """The answer to a command: a MAV_RESULT and, if refused, why."""

    result: MavResult
    reason: str = ""


class StateMachine:
    """Armed flag, mode and failsafe; every method takes vehicle time ``now``."""

    def __init__(self, config: FailsafeConfig = FailsafeConfig()):
        self.config = config
        self.armed = False
        self.mode = Mode.HOLD
        self.failsafe = ""
        self.last_setpoint_t: float | None = None
        self._armed_t = 0.0
        self._took_off = False
        self._landed_since: float | None = None
        self.events: list[str] = []

    def _event(self, text: str) -> None:
        self.events.append(text)

    def streaming(self, now: float) -> bool:
        """True while offboard setpoints arrive (newest younger than the timeout)."""
        age = None if self.last_setpoint_t is None else now - self.last_setpoint_t
        return age is not None and age <= self.config.offboard_loss_s

    def on_setpoint(self, now: float) -> None:
        """A valid attitude target arrived."""
        self.last_setpoint_t = now

    def request_arm(
        self, now: float, landed: bool, blocked: str, force: bool
    ) -> Verdict:
        """Arm; ``blocked`` is a reason the vehicle cannot (crash, lock) or ""."""
        if self.armed:
            return Verdict(MavResult.ACCEPTED)
        if blocked and not force:
            return Verdict(MavResult.DENIED, f"arming refused: {blocked}")
        if not landed and not force:
            return Verdict(
                MavResult.DENIED, "arming refused: vehicle is not on the ground"
            )
        if self.mode is Mode.OFFBOARD and not self.streaming(now):
            return Verdict(
                MavResult.TEMPORARILY_REJECTED, "arming refused: no offboard setpoints"
            )
        self.armed, self._armed_t, self._took_off = True, now, False
        self._landed_since = None
        self._event("armed")
        return Verdict(MavResult.ACCEPTED)

    def request_disarm(self, now: float, landed: bool, force: bool) -> Verdict:
        """Disarm; in the air only with force."""
        if not self.armed:
            return Verdict(MavResult.ACCEPTED)
        if not landed and not force:
            return Verdict(MavResult.DENIED, "disarming refused: vehicle is in the air")
        self._disarm("disarmed")
        return Verdict(MavResult.ACCEPTED)

    def _disarm(self, why: str) -> None:
        self.armed = False
        self._event(why)
        if self.mode is Mode.LAND:
            self._set_mode(Mode.HOLD)
        self.failsafe = ""

    def request_mode(self, now: float, mode: Mode | None) -> Verdict:
        """Switch mode; None is a mode the emulator does not implement."""
        if mode is None:
            return Verdict(MavResult.UNSUPPORTED, "mode not supported by this vehicle")
        if mode is Mode.OFFBOARD and not self.streaming(now):
            return Verdict(
                MavResult.TEMPORARILY_REJECTED,
                "Switching to Offboard is currently not available: no setpoints",
            )
        self.failsafe = ""
        self._set_mode(mode)
        return Verdict(MavResult.ACCEPTED)

    def _set_mode(self, mode: Mode) -> None:
        if mode is not self.mode:
            self.mode = mode
            self._event(f"mode {mode.value}")

    def update(self, now: float, landed: bool) -> None:
        """Apply the timeouts at ``now``; call every control tick."""
        if self.mode is Mode.OFFBOARD and not self.streaming(now):
            self.failsafe = (
                f"offboard setpoints lost for {self.config.offboard_loss_s:g} s"
            )
            self._event(f"failsafe: {self.failsafe} -> {Mode.LAND.value}")
            self._set_mode(Mode.LAND)
        if not self.armed:
            return
        self._took_off |= not landed
        self._landed_since = (self._landed_since or now) if landed else None
        on_ground_for = 0.0 if self._landed_since is None else now - self._landed_since
        if not self._took_off and now - self._armed_t >= self.config.disarm_preflight_s:
            self._disarm("disarmed: no take-off after arming")
        elif (
            self.mode is Mode.LAND and on_ground_for >= self.config.disarm_after_land_s
        ):
            self._disarm("disarmed: landed")

    def take_events(self) -> list[str]:
        """State changes since the last call, oldest first (for the log)."""
        out, self.events = self.events, []
        return out
