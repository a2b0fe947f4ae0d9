"""The log variables, by their firmware names, in the firmware's units.

(crtp.md §5, §10; crazyflie.md §1.) Floats are type 7 unless said:

- ``stabilizer.roll/.pitch/.yaw``, deg: roll > 0 right side down, **pitch
  legacy, > 0 nose up**, yaw > 0 counter-clockwise; the attitude the vehicle
  reports: the onboard estimator's (realism ``estimator``), else the truth
  (the optional ``--attitude-noise`` is not logged);
- ``stabilizer.thrust``: ``control.thrust``, counts (0 ... 65535);
- ``stateEstimate.x/.y/.z``, ``.vx/.vy/.vz``: m, m/s, world (z up): the
  vehicle's own estimate, the one ``LOCAL_POSITION_NED`` reports (an
  `EstimateSource`); ``stateEstimate.roll/.pitch/.yaw`` as ``stabilizer``;
- ``gyro.x/.y/.z``: deg/s, body FLU: the low-passed gyro the controller sees;
- ``acc.x/.y/.z``: g, body FLU (+1 on z at rest): the ideal accelerometer;
- ``pm.vbat``: V, the modelled cell (realism ``battery``), else the constant
  cell of ``sitl.px4.telemetry``; ``pm.vbatMV`` uint16 mV; ``pm.state`` int8,
  0 (on battery);
- ``motor.m1`` ... ``.m4``: the motor commands, counts, uint16 (the
  emulator's choice of type);
- ``kalman.varPX/.varPY/.varPZ``: m², a constant (the estimate does not
  converge, it is there), so ``cflib.utils.reset_estimator`` returns.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

from protocol.crtp.types import LOG_FLOAT, LOG_INT8, LOG_UINT16, ValueType
from sitl.px4.telemetry import BATTERY_CELL_V
from sitl.vehicle import Vehicle

KALMAN_VARIANCE_M2 = 1e-6
"""``kalman.varP*``: (1 mm)², steady (reset_estimator waits for a spread < 0.001)."""


class EstimateReading(Protocol):
    """The vehicle's own estimate (world, z up): what ``LOCAL_POSITION_NED`` sends."""

    @property
    def position_world(self) -> Sequence[float]:
        """Position, m."""
        ...

    @property
    def velocity_world(self) -> Sequence[float]:
        """Velocity, m/s."""
        ...


EstimateSource = Callable[[float], EstimateReading]
"""Vehicle time (s) -> the vehicle's estimate then (``VehicleServer.snapshot``)."""


@dataclass(frozen=True)
class LogInputs:
    """What the variables are read from at one push."""

    vehicle: Vehicle
    estimate: EstimateReading


@dataclass(frozen=True)
class LogVariable:
    """One log TOC entry and how to read it."""

    group: str
    name: str
    vtype: ValueType
    read: Callable[[LogInputs], float]


def legacy_euler_deg(vehicle: Vehicle) -> tuple[float, float, float]:
    """Roll, legacy pitch (> 0 nose up), yaw (CCW > 0) the vehicle reports, deg."""
    w, x, y, z = vehicle.q_world_body_reported
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return math.degrees(roll), -math.degrees(pitch), math.degrees(yaw)


def _euler(k: int) -> Callable[[LogInputs], float]:
    return lambda i: legacy_euler_deg(i.vehicle)[k]


def _position(k: int) -> Callable[[LogInputs], float]:
    return lambda i: float(i.estimate.position_world[k])


def _velocity(k: int) -> Callable[[LogInputs], float]:
    return lambda i: float(i.estimate.velocity_world[k])


def _gyro(k: int) -> Callable[[LogInputs], float]:
    return lambda i: math.degrees(i.vehicle.gyro_body_filtered[k])


def _acc(k: int) -> Callable[[LogInputs], float]:
    return lambda i: float(i.vehicle.specific_force_body_g[k])


def _vbat(i: LogInputs) -> float:
    v = i.vehicle.battery_voltage_v
    return BATTERY_CELL_V if v is None else v


def _motor(k: int) -> Callable[[LogInputs], float]:
    return lambda i: float(i.vehicle.motor_commands[k])


def log_variables() -> tuple[LogVariable, ...]:
    """Every log variable, in TOC order (ids 0 ... n-1)."""
    f = LOG_FLOAT
    axes = ("x", "y", "z")
    out = [LogVariable("stabilizer", n, f, _euler(k))
           for k, n in enumerate(("roll", "pitch", "yaw"))]  # fmt: skip
    out.append(LogVariable("stabilizer", "thrust", f,
                           lambda i: float(i.vehicle.controller.thrust)))  # fmt: skip
    out += [LogVariable("stateEstimate", a, f, _position(k))
            for k, a in enumerate(axes)]  # fmt: skip
    out += [LogVariable("stateEstimate", f"v{a}", f, _velocity(k))
            for k, a in enumerate(axes)]  # fmt: skip
    out += [LogVariable("stateEstimate", n, f, _euler(k))
            for k, n in enumerate(("roll", "pitch", "yaw"))]  # fmt: skip
    out += [LogVariable("gyro", a, f, _gyro(k)) for k, a in enumerate(axes)]
    out += [LogVariable("acc", a, f, _acc(k)) for k, a in enumerate(axes)]
    out += [
        LogVariable("pm", "vbat", f, _vbat),
        LogVariable("pm", "vbatMV", LOG_UINT16, lambda i: _vbat(i) * 1000.0),
        LogVariable("pm", "state", LOG_INT8, lambda i: 0.0),
    ]
    out += [LogVariable("motor", f"m{k + 1}", LOG_UINT16, _motor(k)) for k in range(4)]
    out += [LogVariable("kalman", f"varP{a.upper()}", f, lambda i: KALMAN_VARIANCE_M2)
            for a in axes]  # fmt: skip
    return tuple(out)
