"""Shared helpers for the vehicle-core tests: a hovering vehicle, a setpoint stream."""

from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.thrust_map import hover_command, thrust_function
from sitl.physics.realism import Realism
from sitl.profile import Profile, load_profile
from sitl.vehicle import Vehicle


def hovering(
    profile_or_name: Profile | str,
    z: float = 5.0,
    realism: Realism | None = None,
    seed: int | None = None,
) -> tuple[Vehicle, int]:
    """A vehicle at ``z`` with its motors already at hover thrust, lock released.

    ``realism``: the effects on (None: the ideal vehicle); ``seed``: its noise.
    """
    profile = (
        load_profile(profile_or_name)
        if isinstance(profile_or_name, str)
        else profile_or_name
    )
    u = round(hover_command(profile))
    vehicle = Vehicle(profile, (0.0, 0.0, z), realism=realism, seed=seed)
    thrust = thrust_function(profile.thrust_map)(u)
    vehicle.set_state((0.0, 0.0, z), motor_thrusts_n=[thrust] * 4)
    vehicle.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))
    return vehicle, u


def fly(vehicle: Vehicle, sp: LegacySetpoint, seconds: float) -> None:
    """Send ``sp`` every 10 ms for ``seconds``."""
    for _ in range(round(seconds * 100)):
        vehicle.set_setpoint(sp)
        vehicle.step(10)
