"""The vehicle's parameters as a MAVLink parameter table.

Ground stations download every parameter on connect (``PARAM_REQUEST_LIST``)
and show or set them by name. The emulator publishes its profile (mass,
arm, loop rates, controller gains in the firmware's own units) and its
failsafe timeouts, all as REAL32 (so no INT32 byte-wise encoding is
involved). Profile values are read-only: a ``PARAM_SET`` on one is answered
with its unchanged value (and a STATUSTEXT from the server); the failsafe
timeouts (``COM_*``) can be set.

Names follow the firmware's parameter groups where one exists
(``pid_rate.roll_kp`` -> ``RATE_ROLL_KP``); MAVLink allows 16 characters.
Three carry PX4's names, so that guidance written for a PX4 vehicle reads
them as it would there (``offboard fly --vehicle px4``): ``MPC_THR_HOVER``,
the normalized thrust that holds the vehicle's weight (its hover command,
m g through its own thrust map, over the 60000 of full thrust,
`protocol.thrust`), and ``MC_ROLL_P`` / ``MC_PITCH_P``, the angle loops'
proportional gains (1/s: deg/s per deg, as rad/s per rad in PX4).

With realism on, ``MPC_THR_HOVER`` is the hover command of the vehicle as it
is (`sitl.px4.thrust_command`: cf21's battery-compensated line, or the
uncompensated map at the voltage the cell holds under the hover load at its
present charge), read anew on every request: it rises as the cell drains.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator

from protocol.thrust import LEGACY_THRUST_FULL
from sitl.firmware.thrust_map import hover_command
from sitl.profile import PidGains, Profile
from sitl.px4.state_machine import FailsafeConfig

WRITABLE = {
    "COM_OF_LOSS_T": "offboard_loss_s",
    "COM_DISARM_LAND": "disarm_after_land_s",
    "COM_DISARM_PRFLT": "disarm_preflight_s",
}
"""Settable parameter -> `FailsafeConfig` field."""


def _pid(prefix: str, gains: PidGains | None) -> Iterator[tuple[str, float]]:
    if gains is None:
        return
    yield f"{prefix}_KP", gains.kp
    yield f"{prefix}_KI", gains.ki
    yield f"{prefix}_KD", gains.kd
    yield f"{prefix}_ILIM", gains.integral_limit


def profile_params(profile: Profile) -> dict[str, float]:
    """The read-only parameters of ``profile``, in a stable order."""
    air, c, r = profile.airframe, profile.controller, profile.rates
    table = {
        "CF_MASS": air.mass_kg,
        "CF_ARM": air.arm_m,
        "CF_MOTOR_TAU": profile.motor_time_constant_s,
        "RATE_MAIN_HZ": float(r.main_hz),
        "RATE_ATT_HZ": float(r.attitude_hz),
        "RATE_RATE_HZ": float(r.rate_hz),
        "CMD_THRUST_MIN": float(profile.commander.thrust_min),
        "CMD_THRUST_MAX": float(profile.commander.thrust_max),
        "CMD_WDT_LEVEL": profile.commander.level_out_s,
        "CMD_WDT_CUT": profile.commander.shutdown_s,
        "GYRO_LPF_HZ": c.gyro_lowpass_hz,
    }
    for prefix, gains in (
        ("RATE_ROLL", c.roll_rate),
        ("RATE_PITCH", c.pitch_rate),
        ("RATE_YAW", c.yaw_rate),
        ("ATT_ROLL", c.roll_angle),
        ("ATT_PITCH", c.pitch_angle),
        ("ATT_YAW", c.yaw_angle),
    ):
        table.update(_pid(prefix, gains))
    return table | px4_params(profile)


def px4_params(profile: Profile) -> dict[str, float]:
    """The parameters under PX4's names: hover thrust and the angle P gains.

    Returns:
        ``MPC_THR_HOVER`` (normalized thrust in (0, 1]: the hover command
        over `protocol.thrust.LEGACY_THRUST_FULL`; cf1-2014 about 0.748,
        cf21 about 0.637), ``MC_ROLL_P`` and ``MC_PITCH_P`` (1/s).
    """
    c = profile.controller
    return {
        "MPC_THR_HOVER": hover_command(profile) / LEGACY_THRUST_FULL,
        "MC_ROLL_P": c.roll_angle.kp,
        "MC_PITCH_P": c.pitch_angle.kp,
    }


class ParamTable:
    """Name -> value, with the failsafe timeouts writable."""

    def __init__(
        self,
        profile: Profile,
        failsafe: FailsafeConfig,
        hover_command: Callable[[], float] | None = None,
    ):
        """The table of ``profile``.

        Args:
            profile: the vehicle.
            failsafe: the settable timeouts' initial values.
            hover_command: the vehicle's hover command now, counts
                (`sitl.px4.thrust_command.VehicleThrust.hover_command`);
                None: the profile's ideal map, fixed.
        """
        self._fixed = profile_params(profile)
        self._hover = hover_command
        self.failsafe = failsafe

    def values(self) -> dict[str, float]:
        """All parameters, in index order."""
        live = {
            name: float(getattr(self.failsafe, field))
            for name, field in WRITABLE.items()
        }
        if self._hover is not None:
            live["MPC_THR_HOVER"] = self._hover() / LEGACY_THRUST_FULL
        return self._fixed | live

    def set(self, name: str, value: float) -> bool:
        """Set a writable parameter; False if ``name`` is read-only or unknown."""
        field = WRITABLE.get(name)
        if field is None or not value >= 0:
            return False
        self.failsafe = dataclasses.replace(self.failsafe, **{field: float(value)})
        return True
