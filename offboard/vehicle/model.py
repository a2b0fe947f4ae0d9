"""One vehicle as guidance flies it: mass, thrust limits, thrust model, lag.

A `VehicleModel` comes from a vehicle file (`offboard.vehicle.file`; the
shipped ``cf1-2014`` and ``cf21``) or, for ``--vehicle px4``, from the
vehicle's own parameters (`offboard.vehicle.px4`). The runner checks the
mission's ``[vehicle]`` against it (`offboard.mission.vehicle_check`),
converts force to normalized thrust with its thrust model and leads the
horizontal feed-forward by its attitude lag.

SI units: kg, N, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from offboard.vehicle.thrust_model import LinearThrust
from protocol.frames import GRAVITY_M_S2


@dataclass(frozen=True)
class FittedMap:
    """The thrust model is a fitted thrust map (`offboard.guidance.thrust_map`).

    Attributes:
        path: the map file (TOML).
    """

    path: Path


ThrustSpec = FittedMap | LinearThrust
"""A vehicle's thrust model: a fitted map file, or the linear model itself."""


@dataclass(frozen=True)
class VehicleModel:
    """What guidance knows of the vehicle it flies.

    Attributes:
        name: short name (``cf1-2014``, ``px4``, a file's ``name``).
        mass_kg: total mass, kg (> 0).
        thrust_min_n: smallest total thrust the vehicle holds in flight, N (> 0).
        thrust_max_n: largest total thrust, N (> m g: it can hover).
        thrust: its force-to-thrust conversion (a map file, or linear).
        attitude_lag_s: how far its thrust direction lags the attitude
            asked for, s: the time a step of the closed attitude loop takes
            to 63 % (a first-order equivalent). The runner's horizontal
            feed-forward leads the reference by it.
        attitude_delay_s: the delay its attitude loop adds beyond that
            first-order lag, s (the phase the lag leaves unexplained near
            5 rad/s, as a delay); the feed-forward leads by it too (0: none
            known).
        description: one line.
        source: where the model came from (a file, the vehicle's parameters).
        drag_per_s: its drag as a deceleration per unit velocity, 1/s,
            (x, y, z) (rotor drag at hover rotor speed, divided by the mass;
            `offboard.guidance.vehicle_compensation`); 0: none known.
        tilt_correction_per_s: how fast its onboard attitude estimator pulls
            its tilt toward the accelerometer's direction, 1/s (Mahony's
            twoKp / 2); 0: an attitude estimate that does not lean.
        thrust_lag_s: how far its total thrust lags the command, s: the
            motors' time constant (0: not known, the tracking assumes only
            the loop's delay; `offboard.guidance.gain_design`).
        rotor_radius_m: its rotors' radius, m, for the ground effect (0: not
            modelled). rotor_height_m: the rotor plane's height above the
            ground when landed, m.
        thrust_uncertainty: how much weaker than its thrust model it may
            be in flight, a share of the thrust (a thrust-map error, a cell
            that sags): the flight plans that much below its thrust_max_n.
        battery_reference_v: for a vehicle that does not compensate its
            battery (its thrust per command goes as ``(V / this)^2``), the
            cell's voltage under load at which its thrust model holds, V;
            0: it compensates, or nothing is known
            (`offboard.guidance.battery_sag`).
    """

    name: str
    mass_kg: float
    thrust_min_n: float
    thrust_max_n: float
    thrust: ThrustSpec
    attitude_lag_s: float
    attitude_delay_s: float = 0.0
    description: str = ""
    source: str = ""
    drag_per_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tilt_correction_per_s: float = 0.0
    thrust_lag_s: float = 0.0
    rotor_radius_m: float = 0.0
    rotor_height_m: float = 0.0
    thrust_uncertainty: float = 0.0
    battery_reference_v: float = 0.0

    def __post_init__(self) -> None:
        checks = [
            (_positive(self.mass_kg), "mass_kg", self.mass_kg, "a mass > 0 kg"),
            (_positive(self.thrust_min_n), "thrust_min_n", self.thrust_min_n,
             "a thrust > 0 N"),
            (_positive(self.thrust_max_n) and self.thrust_max_n > self.weight_n,
             "thrust_max_n", self.thrust_max_n,
             f"> the weight m g = {self.weight_n:.6g} N (it must hover)"),
            (self.thrust_max_n > self.thrust_min_n, "thrust_max_n",
             self.thrust_max_n, f"> thrust_min_n = {self.thrust_min_n} N"),
            (math.isfinite(self.attitude_lag_s) and self.attitude_lag_s >= 0,
             "attitude_lag_s", self.attitude_lag_s, "a lag >= 0 s"),
            (math.isfinite(self.attitude_delay_s) and self.attitude_delay_s >= 0,
             "attitude_delay_s", self.attitude_delay_s, "a delay >= 0 s"),
            (len(self.drag_per_s) == 3
             and all(math.isfinite(d) and d >= 0 for d in self.drag_per_s),
             "drag_per_s", self.drag_per_s, "three numbers >= 0 1/s"),
            (math.isfinite(self.tilt_correction_per_s)
             and self.tilt_correction_per_s >= 0, "tilt_correction_per_s",
             self.tilt_correction_per_s, "a rate >= 0 1/s"),
            (math.isfinite(self.thrust_lag_s) and self.thrust_lag_s >= 0,
             "thrust_lag_s", self.thrust_lag_s, "a lag >= 0 s"),
            (math.isfinite(self.rotor_radius_m) and self.rotor_radius_m >= 0,
             "rotor_radius_m", self.rotor_radius_m, "a radius >= 0 m"),
            (math.isfinite(self.rotor_height_m) and self.rotor_height_m >= 0,
             "rotor_height_m", self.rotor_height_m, "a height >= 0 m"),
            (0 <= self.thrust_uncertainty < 0.5, "thrust_uncertainty",
             self.thrust_uncertainty, "a share of the thrust in [0, 0.5)"),
            (math.isfinite(self.battery_reference_v)
             and self.battery_reference_v >= 0, "battery_reference_v",
             self.battery_reference_v, "a voltage >= 0 V"),
        ]  # fmt: skip
        for ok, key, value, expected in checks:
            if not ok:
                raise ValueError(f"vehicle {key} = {value!r}: expected {expected}")

    @property
    def weight_n(self) -> float:
        """The weight m g, N."""
        return self.mass_kg * GRAVITY_M_S2


def _positive(value: float) -> bool:
    """A finite number > 0."""
    return math.isfinite(value) and value > 0
