"""The legacy RPYT setpoint, its thrust rules, the setpoint watchdog and tumbles.

`LegacySetpoint` holds the fields of the CRTP commander packet (port 3,
channel 0, ``<fffH``) exactly as the firmware receives them. Signs
(crazyflie.md §1, §7):

- ``roll_deg`` > 0: right side down (a positive rotation about body x);
- ``pitch_deg`` > 0: **nose up** (the firmware's legacy pitch; cflib's
  ``send_setpoint`` sends its user's pitch negated, so for a cflib user
  +pitch is nose down);
- ``yaw_rate_deg_s`` > 0: **clockwise seen from above**: the firmware
  negates the field ("legacy rate input is inverted") into its
  counter-clockwise-positive yaw rate;
- ``thrust``: uint16 counts.

`Commander` turns packets into the active setpoint per profile:

- thrust: raw < ``thrust_min`` -> 0 (motors off, PIDs reset), otherwise
  min(raw, ``thrust_max``); with ``thrust_lock`` (current firmware) thrust
  is 0 after boot until a packet with thrust == 0 arrives. The rule is
  applied when the packet arrives, as the firmware's CRTP decoder does.
- watchdog ``"commander-2014"``: checked every stabilizer tick. Setpoint
  age (since the last packet, or boot) > ``level_out_s``: LEVEL_OUT, roll
  = pitch = yaw rate = 0, thrust kept; > ``shutdown_s``: CUT, thrust 0. A
  new packet restores normal flight (nothing is latched).
- watchdog ``"supervisor"`` (current firmware): checked at
  ``supervisor_hz`` (25 Hz), so each action comes up to one supervisor
  period after its threshold. Only while flying (some motor above idle in
  the last 2 s): age > ``level_out_s`` -> LEVEL_OUT as above (a fresh
  packet returns to FLYING); age > ``shutdown_s`` -> LOCKED: motors off
  until reboot (a new `Vehicle`).
- tumble check (current firmware, every state, at ``supervisor_hz``): the
  accelerometer's body-z specific force (g; +1 at rest on the feet, -1 on
  the back, +thrust/weight in any free flight) below ``tilt_acc_z_g`` for
  more than ``tilt_time_s``, or below ``upside_down_acc_z_g`` for more than
  ``upside_down_time_s`` -> TUMBLED: motors off until reboot. Free fall
  (|specific force| < ``free_fall_g`` on all axes) restarts both timers.
  The timers start at the first supervisor tick that sees the condition,
  so a vehicle put on its back stops its motors after 0.12 ... 0.16 s.

Times are integer milliseconds of vehicle time (one physics tick = 1 ms).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

from sitl.profile import Profile

_FLYING_HYSTERESIS_MS = 2000
"""The supervisor counts as flying for 2 s after a motor last ran (FW)."""


@dataclass(frozen=True)
class LegacySetpoint:
    """One legacy RPYT packet, as the firmware receives it.

    Attributes:
        roll_deg: roll, deg (> 0: right side down).
        pitch_deg: legacy pitch, deg (> 0: nose up).
        yaw_rate_deg_s: yaw rate, deg/s (> 0: clockwise from above).
        thrust: thrust, counts (uint16, 0 ... 65535).
    """

    roll_deg: float
    pitch_deg: float
    yaw_rate_deg_s: float
    thrust: int

    def __post_init__(self) -> None:
        for name in ("roll_deg", "pitch_deg", "yaw_rate_deg_s"):
            value = getattr(self, name)
            ok = isinstance(value, int | float) and not isinstance(value, bool)
            if not ok or not math.isfinite(value):
                raise ValueError(f"{name} = {value!r}: expected a finite number")
        thrust = self.thrust
        if not isinstance(thrust, int) or isinstance(thrust, bool):
            raise ValueError(f"thrust = {thrust!r}: expected an integer (uint16)")
        if not 0 <= thrust <= 65535:
            raise ValueError(f"thrust = {thrust}: expected 0 <= thrust <= 65535")


class CommanderState(enum.Enum):
    """What the commander / supervisor is doing with the setpoints."""

    IDLE = "idle"
    """Setpoints applied; motors not running (FW: not flying, so no timeouts)."""
    FLYING = "flying"
    """Fresh setpoints applied with the motors running."""
    LEVEL_OUT = "level_out"
    """Setpoint too old: roll = pitch = yaw rate = 0, thrust kept."""
    CUT = "cut"
    """FW-2014: setpoint too old, thrust 0; a new packet restores flight."""
    LOCKED = "locked"
    """FW: setpoint lost while flying; motors off until reboot."""
    TUMBLED = "tumbled"
    """FW: tumble detected; motors off until reboot."""


AccelFunction = Callable[[], tuple[float, float, float]]
"""Returns the accelerometer reading: specific force, body FLU, g."""


class Commander:
    """Setpoint intake, thrust rules, watchdog and tumble detector.

    After each `update`, ``roll``, ``pitch`` (legacy), ``yaw_rate``
    (deg/s, CCW > 0) and ``thrust`` (counts) are the setpoint the controller
    gets, and ``motors_allowed`` says whether the motors may spin.
    """

    def __init__(self, profile: Profile):
        """Set up the commander of ``profile`` at boot (thrust locked if it has it)."""
        params = profile.commander
        self.params = params
        self.tumble = profile.tumble
        rates = profile.rates
        self.supervisor_div = rates.main_hz // rates.supervisor_hz
        self.ms_per_step = 1000 // rates.main_hz
        self.level_out_ms = round(params.level_out_s * 1000)
        self.shutdown_ms = round(params.shutdown_s * 1000)
        self.is_2014 = params.watchdog == "commander-2014"
        self.idle_command = profile.mixer.idle_command
        self.thrust_locked = params.thrust_lock
        self.state = CommanderState.IDLE
        self.last_packet_ms = 0  # FW-2014: boot counts as the last update
        self.sp_roll = self.sp_pitch = self.sp_yaw_rate = 0.0
        self.sp_thrust = 0
        self.roll = self.pitch = self.yaw_rate = 0.0
        self.thrust = 0
        self.motors_allowed = True
        self.last_running_ms: int | None = None
        self.tilt_since_ms: int | None = None
        self.upside_down_since_ms: int | None = None

    def receive(self, sp: LegacySetpoint, now_ms: int) -> None:
        """A packet arrives at ``now_ms``: decode it (thrust rules, lock)."""
        p = self.params
        if sp.thrust == 0:
            self.thrust_locked = False
        raw = sp.thrust
        if self.thrust_locked or raw < p.thrust_min:
            self.sp_thrust = 0
        else:
            self.sp_thrust = min(raw, p.thrust_max)
        self.sp_roll = float(sp.roll_deg)
        self.sp_pitch = float(sp.pitch_deg)
        self.sp_yaw_rate = -float(sp.yaw_rate_deg_s)  # legacy rate input inverted
        self.last_packet_ms = now_ms

    def update(
        self,
        step: int,
        now_ms: int,
        motor_commands: tuple[int, int, int, int],
        accel: AccelFunction,
    ) -> None:
        """One stabilizer tick: watchdog, supervisor, then the active setpoint.

        Args:
            step: the firmware's step counter.
            now_ms: vehicle time, ms.
            motor_commands: the motor commands of the previous tick, counts.
            accel: the accelerometer (called on supervisor ticks only).
        """
        age = now_ms - self.last_packet_ms
        if self.is_2014:
            self._watchdog_2014(age)
        elif step % self.supervisor_div == 0:
            self._supervise(now_ms, age, motor_commands, accel)
        state = self.state
        if state is CommanderState.FLYING or state is CommanderState.IDLE:
            self.roll, self.pitch = self.sp_roll, self.sp_pitch
            self.yaw_rate, self.thrust = self.sp_yaw_rate, self.sp_thrust
        elif state is CommanderState.LEVEL_OUT:
            self.roll = self.pitch = self.yaw_rate = 0.0
            self.thrust = self.sp_thrust
        else:
            self.roll = self.pitch = self.yaw_rate = 0.0
            self.thrust = 0
        self.motors_allowed = not (
            state is CommanderState.LOCKED or state is CommanderState.TUMBLED
        )

    def _watchdog_2014(self, age_ms: int) -> None:
        if age_ms > self.shutdown_ms:
            self.state = CommanderState.CUT
        elif age_ms > self.level_out_ms:
            self.state = CommanderState.LEVEL_OUT
        elif self.sp_thrust > 0:
            self.state = CommanderState.FLYING
        else:
            self.state = CommanderState.IDLE

    def _supervise(
        self,
        now_ms: int,
        age_ms: int,
        motor_commands: tuple[int, int, int, int],
        accel: AccelFunction,
    ) -> None:
        if self.state in (CommanderState.LOCKED, CommanderState.TUMBLED):
            return
        if self.tumble.enabled and self._tumbled(now_ms, accel()):
            self.state = CommanderState.TUMBLED
            return
        if max(motor_commands) > self.idle_command:
            self.last_running_ms = now_ms
        flying = (
            self.last_running_ms is not None
            and now_ms - self.last_running_ms < _FLYING_HYSTERESIS_MS
        )
        if not flying:
            self.state = CommanderState.IDLE
        elif age_ms > self.shutdown_ms:
            self.state = CommanderState.LOCKED
        elif age_ms > self.level_out_ms:
            self.state = CommanderState.LEVEL_OUT
        else:
            self.state = CommanderState.FLYING

    def _tumbled(self, now_ms: int, acc: tuple[float, float, float]) -> bool:
        t = self.tumble
        ax, ay, az = acc
        ff = t.free_fall_g
        if abs(ax) < ff and abs(ay) < ff and abs(az) < ff:
            self.tilt_since_ms = self.upside_down_since_ms = None
            return False
        if az < t.tilt_acc_z_g:
            if self.tilt_since_ms is None:
                self.tilt_since_ms = now_ms
        else:
            self.tilt_since_ms = None
        if az < t.upside_down_acc_z_g:
            if self.upside_down_since_ms is None:
                self.upside_down_since_ms = now_ms
        else:
            self.upside_down_since_ms = None
        tilt = self.tilt_since_ms
        upside = self.upside_down_since_ms
        return (tilt is not None and now_ms - tilt > t.tilt_time_s * 1000) or (
            upside is not None and now_ms - upside > t.upside_down_time_s * 1000
        )
