"""The parameters, by their firmware names, read from and written to the vehicle.

(crtp.md §10.) Served, in TOC order:

- ``pid_rate.{roll,pitch,yaw}_{kp,ki,kd}`` and ``pid_attitude.{roll,pitch,
  yaw}_{kp,ki,kd}`` (float): the emulator's **live** controller gains
  (``Vehicle.controller``); a write changes the PID at once, as on the
  firmware. The 2014 profile has no yaw angle loop: no ``pid_attitude.yaw_*``.
  Non-finite values are refused.
- ``stabilizer.estimator`` (uint8, 1): 0 (auto), 1 (complementary) and 2
  (Kalman) are accepted and kept: the emulator's ideal estimate stands for
  either; others are refused.
- ``stabilizer.controller`` (uint8, 1 PID): 0 (auto, the PID) and 1 are
  accepted; any other controller is refused (the emulator has only the PID).
- ``stabilizer.stop`` (uint8, 0): non-zero stops the motors, 0 lets them
  run again, when the vehicle speaks CRTP only; next to MAVLink the
  MAVLink face's arming owns the motors, and a non-zero write is refused.
- ``commander.enHighLevel`` (uint8, 0): 0 is accepted; 1 is refused (the
  emulator has no high-level commander).
- ``kalman.resetEstimation`` (uint8, 0): accepted; the estimate needs no
  reset, and the flag reads 0 again, as the firmware clears it.
- ``firmware.revision0`` (uint32), ``.revision1`` (uint16), ``.modified``
  (uint8): read-only, as in the firmware.

A refusal is a text saying why (`ParamEntry.write` returns it); the
protocol side (`sitl.crtp.param`) answers with the unchanged value.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from protocol.crtp.types import (
    PARAM_FLOAT,
    PARAM_READ_ONLY,
    PARAM_UINT8,
    PARAM_UINT16,
    PARAM_UINT32,
    ValueType,
)
from sitl.firmware.pid import Pid
from sitl.vehicle import Vehicle

Value = float | int
Writer = Callable[[Value], str | None]
"""Applies a value; returns why it is refused, or None when applied."""

ESTIMATORS = {0: "auto", 1: "complementary", 2: "Kalman"}
CONTROLLERS = {0: "auto (PID)", 1: "PID"}


@dataclass(frozen=True)
class ParamEntry:
    """One parameter: name, type, how to read it and (unless read-only) write it."""

    group: str
    name: str
    vtype: ValueType
    read: Callable[[], Value]
    write: Writer | None = None

    @property
    def read_only(self) -> bool:
        """No writer: the 0x40 flag in the TOC; cflib refuses to write it."""
        return self.write is None

    @property
    def type_byte(self) -> int:
        """The TOC type byte: the type code, plus 0x40 when read-only."""
        return self.vtype.code | (PARAM_READ_ONLY if self.read_only else 0)

    @property
    def complete_name(self) -> str:
        """``group.name``."""
        return f"{self.group}.{self.name}"


class _Setting:
    """A stored uint8 setting with the values it accepts."""

    def __init__(self, value: int, accepted: dict[int, str], refusal: str) -> None:
        self.value = value
        self.accepted = accepted
        self.refusal = refusal

    def read(self) -> Value:
        return self.value

    def write(self, value: Value) -> str | None:
        if int(value) not in self.accepted:
            return f"{value}: {self.refusal}"
        self.value = int(value)
        return None


def _gain(group: str, axis: str, pid: Pid, attr: str) -> ParamEntry:
    def write(value: Value) -> str | None:
        if not math.isfinite(value):
            return f"{value}: expected a finite gain"
        setattr(pid, attr, float(value))
        return None

    read = lambda: getattr(pid, attr)  # noqa: E731
    return ParamEntry(group, f"{axis}_{attr}", PARAM_FLOAT, read, write)


def _pid_entries(vehicle: Vehicle) -> list[ParamEntry]:
    c = vehicle.controller
    loops = (
        ("pid_rate", "roll", c.roll_rate), ("pid_rate", "pitch", c.pitch_rate),
        ("pid_rate", "yaw", c.yaw_rate), ("pid_attitude", "roll", c.roll),
        ("pid_attitude", "pitch", c.pitch), ("pid_attitude", "yaw", c.yaw),
    )  # fmt: skip
    out = []
    for group, axis, pid in loops:
        if pid is None:
            continue
        out += [_gain(group, axis, pid, attr) for attr in ("kp", "ki", "kd")]
    return out


def _stop_entry(vehicle: Vehicle, owns_motors: bool) -> ParamEntry:
    state = {"stop": 0}

    def write(value: Value) -> str | None:
        if not owns_motors:
            if value:
                return (f"{value}: the MAVLink face's arming owns the motors here "
                        "(sitl --link none for a CRTP-only vehicle)")  # fmt: skip
            return None
        state["stop"] = int(value)
        vehicle.set_motors_enabled(not value)
        return None

    return ParamEntry("stabilizer", "stop", PARAM_UINT8, lambda: state["stop"], write)


def param_entries(vehicle: Vehicle, owns_motors: bool) -> tuple[ParamEntry, ...]:
    """Every parameter of ``vehicle``, in TOC order (ids 0 ... n-1).

    Args:
        vehicle: the emulated vehicle (its controller's PIDs are read and
            written in place).
        owns_motors: True when CRTP is the vehicle's only face, so
            ``stabilizer.stop`` may switch the motors.
    """
    estimator = _Setting(1, ESTIMATORS, "expected 0, 1 or 2 (the emulator's "
                         "ideal estimate stands for either)")  # fmt: skip
    controller = _Setting(1, CONTROLLERS, "expected 0 or 1: the emulator has "
                          "only the PID controller")  # fmt: skip
    high_level = _Setting(0, {0: "off"}, "the emulator has no high-level commander")
    reset = _Setting(0, {0: "", 1: ""}, "expected 0 or 1")

    def reset_write(value: Value) -> str | None:
        refused = reset.write(value)
        reset.value = 0  # done at once: the firmware clears the flag after a reset
        return refused

    u8 = PARAM_UINT8
    return tuple(_pid_entries(vehicle)) + (
        ParamEntry("stabilizer", "estimator", u8, estimator.read, estimator.write),
        ParamEntry("stabilizer", "controller", u8, controller.read, controller.write),
        _stop_entry(vehicle, owns_motors),
        ParamEntry("commander", "enHighLevel", u8, high_level.read, high_level.write),
        ParamEntry("kalman", "resetEstimation", u8, reset.read, reset_write),
        ParamEntry("firmware", "revision0", PARAM_UINT32, lambda: 0),
        ParamEntry("firmware", "revision1", PARAM_UINT16, lambda: 0),
        ParamEntry("firmware", "modified", u8, lambda: 1),
    )
