"""What a recording says about its flight: the vehicle, its gains, the mission file."""

from __future__ import annotations

from offboard.flight_plan import FeedForward
from offboard.guidance.tracking import TrackingGains
from offboard.mission.file import resolve_mission
from offboard.vehicle.model import FittedMap, VehicleModel


def vehicle_info(
    name: str,
    vehicle: VehicleModel | None,
    gains: TrackingGains | None,
    ff: FeedForward,
) -> dict[str, object]:
    """The vehicle flown, for the recording's metadata (SI units, s).

    Args:
        name: what ``--vehicle`` named (a file, or ``px4``).
        vehicle: its model, or None before it is known (only the name then).
        gains: the tracking gains flown (None with no model).
        ff: the feed-forward's leads flown, s.
    """
    if vehicle is None or gains is None:
        return {"name": name}
    thrust = f"map {vehicle.thrust.path}"
    if not isinstance(vehicle.thrust, FittedMap):
        thrust = f"linear, hover fraction {vehicle.thrust.hover_fraction:.4g}"
    v = vehicle
    return {"name": v.name, "source": v.source, "mass_kg": v.mass_kg,
            "thrust_min_n": v.thrust_min_n, "thrust_max_n": v.thrust_max_n,
            "thrust": thrust, "attitude_lag_s": v.attitude_lag_s,
            "attitude_delay_s": v.attitude_delay_s,
            "thrust_lag_s": v.thrust_lag_s, "drag_per_s": list(v.drag_per_s),
            "tilt_correction_per_s": v.tilt_correction_per_s,
            "ff_lead_s": ff.lead_s, "ff_lead_z_s": ff.lead_z_s,
            "ff_delay_s": ff.delay_s,
            "gains": {"kp": gains.kp.tolist(), "kd": gains.kd.tolist(),
                      "ki": gains.ki_active.tolist()}}  # fmt: skip


def mission_source(mission: str) -> str:
    """The mission's file path as resolved, or the name given if it resolves to none."""
    try:
        return str(resolve_mission(mission))
    except (OSError, ValueError):
        return mission


def mission_text(mission: str) -> str:
    """The mission file's text, or "" if there is no file to read."""
    try:
        return resolve_mission(mission).read_text()
    except (OSError, ValueError):
        return ""
