"""Vehicle files: the TOML format of a `VehicleModel`, for any airframe.

The format (``docs/vehicles.md``; the shipped ``offboard/vehicle/shipped``)::

    name = "cf21"                  # the vehicle's name (summaries, checks)
    description = "..."            # optional
    mass_kg = 0.029                # kg, > 0
    thrust_min_n = 0.052           # N, > 0: the least total thrust it holds flying
    thrust_max_n = 0.557           # N, > thrust_min_n and > m g
    attitude_lag_s = 0.15          # s, >= 0: 63 % time of its attitude loop's step
    attitude_delay_s = 0.023       # optional, s: its attitude loop's delay beyond that
    drag_per_s = [0.25, 0.25, 0.28]  # optional, 1/s: drag deceleration per m/s
    tilt_correction_per_s = 0.4    # optional, 1/s: its estimator's lean rate
    thrust_lag_s = 0.072           # optional, s: its motors' time constant
    rotor_radius_m = 0.023         # optional, m: for the ground effect (0: none)
    rotor_height_m = 0.02          # optional, m: rotor plane above the ground, landed
    thrust_uncertainty = 0.05      # optional, share: how much weaker it may fly (0)
    battery_reference_v = 3.98     # optional, V: uncompensated, thrust ~ (V/this)^2

    [thrust]
    model = "map"                  # a fitted thrust map ...
    map = "cf21"                   # shipped name or file (relative to this file)
    # model = "linear"             # ... or normalized thrust = hover F / (m g)
    # hover_fraction = 0.45        # normalized thrust at hover, 0 < h < 1

Every error names the file, the key, the value and what was expected, e.g.
``cf21.toml: mass_kg = -1: expected a number > 0 kg``
(`protocol.config_file` reads the tables).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from offboard.errors import InputError
from offboard.shipped import find_file, shipped_names
from offboard.vehicle.model import FittedMap, ThrustSpec, VehicleModel
from offboard.vehicle.thrust_model import LinearThrust
from protocol.config_file import TableReader, read_toml
from protocol.frames import GRAVITY_M_S2

_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "mass_kg", "thrust_min_n", "thrust_max_n")
    + ("attitude_lag_s", "attitude_delay_s", "thrust", "drag_per_s")
    + ("tilt_correction_per_s",)
    + ("thrust_lag_s", "rotor_radius_m", "rotor_height_m", "thrust_uncertainty")
    + ("battery_reference_v",),
    "map": ("model", "map"),
    "linear": ("model", "hover_fraction"),
}
THRUST_MODELS = ("map", "linear")
"""``[thrust].model``: a fitted thrust map, or linear with a hover fraction."""
SHIPPED = "vehicle/shipped"
"""Where the shipped vehicle files are, inside the ``offboard`` package."""


class VehicleError(InputError):
    """A vehicle file value is missing, mistyped or out of range (file, key, value)."""


def vehicle_names() -> list[str]:
    """Names of the vehicle files that ship with the package."""
    return shipped_names(SHIPPED)


def resolve_vehicle(name_or_path: str | Path, also: str = "") -> Path:
    """A vehicle file as given, or the shipped one of that name.

    Args:
        name_or_path: a file, or a shipped name (``cf21``).
        also: what else the caller accepts, for the message (``", or px4"``).

    Raises:
        VehicleError: neither.
    """
    found = find_file(name_or_path, SHIPPED)
    if found is not None:
        return found
    names = ", ".join(vehicle_names())
    raise VehicleError(
        "vehicle",
        str(name_or_path),
        f"a vehicle file or a shipped vehicle: {names}{also}",
    )


def load_vehicle(name_or_path: str | Path) -> VehicleModel:
    """Read and check a vehicle file (or a shipped vehicle by name).

    Raises:
        VehicleError: naming the file, the key, the value and the expectation.
    """
    path = resolve_vehicle(name_or_path)
    doc = read_toml(path, VehicleError)
    try:
        return vehicle_from_dict(doc, path.parent, str(path))
    except VehicleError as exc:
        raise exc.with_source(str(path)) from None


def vehicle_from_dict(doc: dict[str, Any], folder: Path, source: str) -> VehicleModel:
    """Build a `VehicleModel` from a parsed vehicle file.

    Args:
        doc: the parsed TOML.
        folder: where a relative ``[thrust].map`` is looked for first.
        source: the model's ``source`` (the file).

    Raises:
        VehicleError: naming the key, the value and the expectation (no
            file: `load_vehicle` adds it).
    """
    root = TableReader(doc, error=VehicleError)
    root.allow(*_KEYS[""])
    mass = root.number("mass_kg", positive=True, unit="kg")
    thrust_min = root.number("thrust_min_n", positive=True, unit="N")
    thrust_max = root.number("thrust_max_n", positive=True, unit="N")
    weight = mass * GRAVITY_M_S2
    if thrust_max <= max(thrust_min, weight):
        root.fail("thrust_max_n", thrust_max,
                  f"> thrust_min_n = {thrust_min} N and > the weight m g = "
                  f"{weight:.6g} N (mass_kg = {mass})")  # fmt: skip
    return VehicleModel(
        name=root.string("name", non_empty=True),
        description=str(root.get("description", "")),
        mass_kg=mass,
        thrust_min_n=thrust_min,
        thrust_max_n=thrust_max,
        thrust=_thrust(root.table("thrust"), mass, folder),
        attitude_lag_s=root.number("attitude_lag_s", low=0.0, unit="s"),
        attitude_delay_s=root.number(
            "attitude_delay_s", low=0.0, high=1.0, unit="s", default=0.0
        ),
        source=source,
        drag_per_s=_drag(root),
        tilt_correction_per_s=root.number(
            "tilt_correction_per_s", low=0.0, unit="1/s", default=0.0
        ),
        thrust_lag_s=root.number("thrust_lag_s", low=0.0, unit="s", default=0.0),
        rotor_radius_m=root.number("rotor_radius_m", low=0.0, unit="m", default=0.0),
        rotor_height_m=root.number("rotor_height_m", low=0.0, unit="m", default=0.0),
        thrust_uncertainty=root.number(
            "thrust_uncertainty", low=0.0, high=0.49, default=0.0
        ),
        battery_reference_v=root.number(
            "battery_reference_v", low=0.0, high=60.0, unit="V", default=0.0
        ),
    )


def _drag(root: TableReader) -> tuple[float, float, float]:
    """``drag_per_s``: three decelerations per unit velocity >= 0, 1/s (default 0)."""
    if root.get("drag_per_s") is None:
        return (0.0, 0.0, 0.0)
    x, y, z = root.numbers("drag_per_s", 3)
    if min(x, y, z) < 0:
        root.fail("drag_per_s", [x, y, z], "three numbers >= 0 1/s")
    return (x, y, z)


def _thrust(t: TableReader, mass: float, folder: Path) -> ThrustSpec:
    """``[thrust]``: the fitted map's file, or the linear model."""
    model = t.choice("model", THRUST_MODELS)
    t.allow(*_KEYS[model])
    if model == "linear":
        hover = t.number("hover_fraction", low=0.0, high=1.0)
        if not 0.0 < hover < 1.0:
            t.fail("hover_fraction", hover, "a normalized thrust 0 < hover < 1")
        return LinearThrust(hover, mass)
    name = t.string("map", non_empty=True)
    beside = folder / name
    found = beside if beside.is_file() else find_file(name, "guidance/thrust_maps")
    if found is None:
        maps = ", ".join(shipped_names("guidance/thrust_maps"))
        t.fail("map", name, f"a thrust map file (beside the vehicle file) or a "
                            f"shipped map: {maps}")  # fmt: skip
    return FittedMap(found)
