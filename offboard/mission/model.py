"""Missions: one planning problem as a frozen, validated value.

Frame: the planner's world frame, x and y horizontal, z up, gravity
``(0, 0, -9.81)`` m/s^2. Positions in m, velocities in m/s, times in s,
angles in rad. A "free" component is NaN in a waypoint and -inf/+inf in a
bound, so the formulation can drop it.

Timed constraints (waypoints, corridors) are written in seconds of
``Mission.tf``. When the mission asks for its final time to be found
(``time_mode`` is ``min_time`` or ``min_fuel``), ``tf`` is the reference
final time and every timed constraint scales with the tf the search tries
(`Mission.with_tf`), so a waypoint at half the reference time stays at half
the flight.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from offboard.errors import InputError
from offboard.mission import limits
from offboard.mission.obstacles import Box, Cylinder
from offboard.mission.obstacles import describe as describe_obstacle
from protocol.frames import GRAVITY_WORLD


class MissionError(InputError):
    """A mission value is missing, mistyped or inconsistent (file, key, value)."""


class TimeMode(enum.Enum):
    """How the final time is chosen."""

    FIXED = "fixed"
    """Fly in exactly ``Mission.tf`` seconds."""
    MIN_TIME = "min"
    """Minimum feasible final time (to 1 %), then minimum fuel at it."""
    MIN_FUEL = "min_fuel"
    """Free final time: the tf of least fuel (golden-section search)."""


@dataclass(frozen=True)
class VehicleLimits:
    """What the planner needs to know of the vehicle.

    Attributes:
        mass: kg.
        thrust_min: smallest total thrust the motors hold, N (> 0).
        thrust_max: largest total thrust, N.
        tilt_max: half-angle of the thrust pointing cone about +z, rad.
        jerk_max: largest change rate of the commanded acceleration vector
            ``|du/dt|``, m/s^3 (``inf``: none, the thesis). The onboard
            attitude loop turns the thrust vector only so fast; a plan
            within this rate can be tracked where a bang-bang one lags.
        profile: the vehicle file the mass and thrust limits were taken
            from (``[vehicle].profile``), or None: the mission states them.
    """

    mass: float
    thrust_min: float
    thrust_max: float
    tilt_max: float
    jerk_max: float = math.inf
    profile: str | None = None

    def __post_init__(self) -> None:
        _check(self.mass > 0, "[vehicle].mass", self.mass, "> 0 kg")
        _check(self.thrust_min > 0, "[vehicle].thrust_min", self.thrust_min, "> 0 N")
        _check(
            self.thrust_max > self.thrust_min,
            "[vehicle].thrust_max",
            self.thrust_max,
            f"> thrust_min = {self.thrust_min} N",
        )
        _check(
            0 < self.tilt_max < math.pi / 2,
            "[vehicle].tilt_max_deg",
            round(math.degrees(self.tilt_max), 9),
            "0 < tilt < 90 deg",
        )
        _check(
            self.jerk_max > 0
            and (self.jerk_max <= limits.MAX_JERK_M_S3 or self.jerk_max == math.inf),
            "[vehicle].jerk_max",
            self.jerk_max,
            f"a rate in (0, {limits.MAX_JERK_M_S3:g}] m/s^3 {limits.WHY}",
        )

    @property
    def rho1(self) -> float:
        """Lower bound on the commanded acceleration norm, m/s^2."""
        return self.thrust_min / self.mass

    @property
    def rho2(self) -> float:
        """Upper bound on the commanded acceleration norm, m/s^2."""
        return self.thrust_max / self.mass


@dataclass(frozen=True, eq=False)
class Waypoint:
    """Position at the node nearest ``time``; NaN components are free."""

    time: float
    position: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen(self.position))


@dataclass(frozen=True, eq=False)
class Corridor:
    """``lower <= position <= upper`` on ``start <= t <= end``; inf is free."""

    start: float
    end: float
    lower: np.ndarray
    upper: np.ndarray
    name: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", _frozen(self.lower))
        object.__setattr__(self, "upper", _frozen(self.upper))


@dataclass(frozen=True, eq=False)
class Mission:
    """One lossless-convex planning problem (thesis problems 5 and 6).

    Attributes:
        name: label for summaries.
        vehicle: thrust and tilt limits.
        tf: final time, s (the reference tf unless ``time_mode`` is FIXED).
        time_mode: how the final time is chosen.
        steps: number of zero-order-hold intervals N, dt = tf / N.
        room_lower, room_upper: position bounds at every node, m, (3,).
        start_position, start_velocity: initial state, m and m/s, (3,).
        final_position, final_velocity: final state, m and m/s, (3,).
        waypoints: position constraints at single nodes.
        corridors: position boxes over time windows.
        obstacles: keep-out shapes at every time (planned by sequential
            convex programming, `offboard.planning.nonconvex.scp`).
        gravity: m/s^2 in the world frame, (3,).
        start_accel: the commanded u just before the start, m/s^2, (3,), or
            None. With a finite ``jerk_max`` the first input stays within
            ``jerk_max dt`` of it (an in-flight replan joins the plan it
            replaces without a step in the thrust vector); None holds an
            end at rest near hover instead.
    """

    vehicle: VehicleLimits
    tf: float
    steps: int
    room_lower: np.ndarray
    room_upper: np.ndarray
    start_position: np.ndarray
    start_velocity: np.ndarray
    final_position: np.ndarray
    final_velocity: np.ndarray
    waypoints: tuple[Waypoint, ...] = ()
    corridors: tuple[Corridor, ...] = ()
    obstacles: tuple[Box | Cylinder, ...] = ()
    time_mode: TimeMode = TimeMode.FIXED
    name: str = "mission"
    gravity: np.ndarray = field(default_factory=lambda: GRAVITY_WORLD.copy())
    start_accel: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in _VECTOR_FIELDS:
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        if self.start_accel is not None:
            object.__setattr__(self, "start_accel", _frozen(self.start_accel))
            a = self.start_accel
            ok = a.shape == (3,) and bool(np.isfinite(a).all())
            _check(ok, "start_accel", a.tolist, "3 finite components, m/s^2")
        validate(self)

    @property
    def dt(self) -> float:
        """Zero-order-hold interval, s."""
        return self.tf / self.steps

    def with_tf(self, tf: float) -> Mission:
        """Same mission flown in ``tf`` s, timed constraints scaled with it.

        A valid mission scaled in time stays valid (every time keeps its
        share of tf), so only the new tf is checked: a tf search probes
        this about ten times per plan and full validation cost more than
        the probe's program (`_derived`).
        """
        _check(tf > 0 and math.isfinite(tf), "[time].tf", tf, "a time > 0 s")

        def scaled(time: float) -> float:
            return min(tf, time / self.tf * tf)

        return _derived(
            self,
            tf=tf,
            waypoints=tuple(_derived(w, time=scaled(w.time)) for w in self.waypoints),
            corridors=tuple(
                _derived(c, start=scaled(c.start), end=scaled(c.end))
                for c in self.corridors
            ),
        )

    def with_steps(self, steps: int) -> Mission:
        """Same mission on a grid of ``steps`` intervals."""
        return dataclasses.replace(self, steps=steps)


_VECTOR_FIELDS = (
    "room_lower",
    "room_upper",
    "start_position",
    "start_velocity",
    "final_position",
    "final_velocity",
    "gravity",
)


_Record = TypeVar("_Record", "Mission", "Waypoint", "Corridor")


def _derived(obj: _Record, **changes: object) -> _Record:
    """A copy of a validated frozen record with ``changes``, not validated again.

    Only for changes that keep a valid record valid (`Mission.with_tf`);
    the arrays are shared, which is safe because they are read-only.
    """
    new = object.__new__(type(obj))
    new.__dict__.update(obj.__dict__)
    new.__dict__.update(changes)
    return new


def _frozen(values: object) -> np.ndarray:
    """A read-only float copy, so a frozen dataclass stays frozen."""
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


def _check(
    ok: bool,
    key: str,
    value: object | Callable[[], object],
    expected: str | Callable[[], str],
) -> None:
    """Raise `MissionError` unless ``ok``.

    ``value`` and ``expected`` may be given as callables, called only when
    the check fails: the messages that list arrays cost more than the
    checks themselves, and a replan validates a mission twenty times a
    second.
    """
    if not ok:
        v = value() if callable(value) else value
        raise MissionError(key, v, expected() if callable(expected) else expected)


def _listed(a: np.ndarray) -> list[float | str]:
    return [float(x) if math.isfinite(x) else "free" for x in a]


def validate(m: Mission) -> None:
    """Raise `MissionError` on the first inconsistent value of ``m``."""
    _check(m.tf > 0 and math.isfinite(m.tf), "[time].tf", m.tf, "a time > 0 s")
    _check(
        isinstance(m.steps, int) and m.steps >= 2,
        "[time].steps",
        m.steps,
        "an int >= 2",
    )
    for name in _VECTOR_FIELDS:
        value = getattr(m, name)
        _check(value.shape == (3,), name, value.tolist, "3 components")
    check_limits(m)
    _check_bounds("[room]", m.room_lower, m.room_upper)
    for key in ("start", "final"):
        pos, vel = getattr(m, f"{key}_position"), getattr(m, f"{key}_velocity")
        _check(bool(np.isfinite(pos).all()), f"[{key}].position", pos.tolist, "numbers")
        _check(bool(np.isfinite(vel).all()), f"[{key}].velocity", vel.tolist, "numbers")
        inside = ((m.room_lower <= pos) & (pos <= m.room_upper)).all()
        _check(
            bool(inside),
            f"[{key}].position",
            pos.tolist,
            lambda: (
                f"inside the room {_listed(m.room_lower)} .. {_listed(m.room_upper)}"
            ),
        )
    for i, w in enumerate(m.waypoints):
        _check_waypoint(m, i, w)
    for i, c in enumerate(m.corridors):
        _check_corridor(m, i, c)
    for i, o in enumerate(m.obstacles):
        _check_obstacle(m, i, o)


_LIMITS = limits.WHY


def check_limits(m: Mission) -> None:
    """Raise `MissionError` on the first value of ``m`` beyond `limits`.

    O(waypoints + corridors); runs before anything else is checked or
    built, so no later check works on an oversize or extreme mission. The
    final time's limit is checked where it comes in (`check_tf_limit`).
    """
    _check(
        m.steps <= limits.MAX_STEPS,
        "[time].steps",
        m.steps,
        f"an int in [2, {limits.MAX_STEPS}] {_LIMITS}",
    )
    counts = (
        ("[[waypoints]]", len(m.waypoints), _distinct_waypoints(m)),
        ("[[corridors]]", len(m.corridors), _distinct_corridors(m)),
        ("[[obstacles]]", len(m.obstacles), 0),
    )
    for key, count, distinct in counts:
        most = limits.MAX_OBSTACLES if key == "[[obstacles]]" else limits.MAX_TABLES
        _check(count <= most, key, count, f"at most {most} tables {_LIMITS}")
        _check(
            distinct <= limits.MAX_DISTINCT,
            key,
            count,
            f"at most {limits.MAX_DISTINCT} different tables (it has {distinct}; "
            f"identical ones count once) {_LIMITS}",
        )
    coordinates = _coordinates(m)
    every = np.concatenate([x.ravel() for _, x in coordinates])
    if (np.abs(every[np.isfinite(every)]) > limits.MAX_COORDINATE_M).any():
        for key, x in coordinates:  # the first one out, for the message
            _check(
                not np.any(np.abs(x[np.isfinite(x)]) > limits.MAX_COORDINATE_M),
                key,
                _listed(x),
                f"coordinates within +-{limits.MAX_COORDINATE_M:g} m {_LIMITS}",
            )
    for key, v in (("[start].velocity", m.start_velocity),
                   ("[final].velocity", m.final_velocity)):  # fmt: skip
        _check(
            not (np.abs(v) > limits.MAX_SPEED_M_S).any(),
            key,
            v.tolist,
            f"components within +-{limits.MAX_SPEED_M_S:g} m/s {_LIMITS}",
        )
    _check_thrust_to_weight(m.vehicle, float(np.linalg.norm(m.gravity)))


def check_tf_limit(tf: float, key: str = "[time].tf") -> None:
    """Raise `MissionError` when a final time asked for is over `limits.MAX_TF_S`.

    Checked where a final time comes in (the file's ``tf`` and
    ``reference_tf``, ``offboard plan --tf``), not on every `Mission`: a
    minimum-time search may try up to 100 times the mission's tf.
    """
    _check(  # NaN and tf <= 0 are `validate`'s: "a time > 0 s"
        not tf > limits.MAX_TF_S,
        key,
        tf,
        f"a time <= {limits.MAX_TF_S:g} s {_LIMITS}",
    )


def _distinct_waypoints(m: Mission) -> int:
    """Waypoints that differ in time or position (NaN components included)."""
    return len({(w.time, w.position.tobytes()) for w in m.waypoints})


def _distinct_corridors(m: Mission) -> int:
    """Corridors that differ in window or bounds."""
    return len(
        {(c.start, c.end, c.lower.tobytes(), c.upper.tobytes()) for c in m.corridors}
    )


def _coordinates(m: Mission) -> list[tuple[str, np.ndarray]]:
    """Every position-like vector of ``m`` with its key, m (free: infinite/NaN)."""
    out = [
        ("[room].lower", m.room_lower),
        ("[room].upper", m.room_upper),
        ("[start].position", m.start_position),
        ("[final].position", m.final_position),
    ]
    out += [
        (f"[[waypoints]][{i}].position", w.position) for i, w in enumerate(m.waypoints)
    ]
    for i, c in enumerate(m.corridors):
        out += [
            (f"[[corridors]][{i}].lower", c.lower),
            (f"[[corridors]][{i}].upper", c.upper),
        ]
    out += [
        (f"[[obstacles]][{i}]", _obstacle_extent(o)) for i, o in enumerate(m.obstacles)
    ]
    return out


def _check_thrust_to_weight(v: VehicleLimits, g: float) -> None:
    """``thrust_max`` within `limits.MAX_THRUST_TO_WEIGHT` weights (``g``: m/s^2)."""
    weight = v.mass * g
    ratio = v.thrust_max / weight if weight > 0 else math.inf
    _check(
        g == 0 or ratio <= limits.MAX_THRUST_TO_WEIGHT,
        "[vehicle].thrust_max",
        v.thrust_max,
        f"at most {limits.MAX_THRUST_TO_WEIGHT:g} times the weight, mass x |g| = "
        f"{v.mass:g} kg x {g:g} m/s^2 = {weight:.3g} N (it is {ratio:.3g} times "
        f"it; check mass and thrust_max) {_LIMITS}",
    )


def _obstacle_extent(o: Box | Cylinder) -> np.ndarray:
    """The coordinates that place a keep-out shape, m."""
    if isinstance(o, Box):
        return np.concatenate([o.lo_world, o.hi_world])
    c, r = o.center_xy_world, o.radius_m
    return np.array([c[0] - r, c[0] + r, c[1] - r, c[1] + r, o.z_lo_m, o.z_hi_m])


def _check_obstacle(m: Mission, i: int, o: Box | Cylinder) -> None:
    key = f"[[obstacles]][{i}]"
    _check(
        m.time_mode is TimeMode.FIXED,
        "[time].tf",
        m.time_mode.value,
        "a time in s (obstacles are planned at a fixed tf)",
    )
    for end in ("start", "final"):
        pos = getattr(m, f"{end}_position")
        _check(
            float(o.signed_distance(pos)) > 0,
            f"[{end}].position",
            pos.tolist,
            f"outside {key} ({describe_obstacle(o)})",
        )


def _check_bounds(key: str, lower: np.ndarray, upper: np.ndarray) -> None:
    _check(
        not bool((np.isnan(lower) | np.isnan(upper)).any()),
        f"{key}.lower/upper",
        lambda: [_listed(lower), _listed(upper)],
        "numbers or 'free'",
    )
    bad = lower > upper
    _check(
        not bool(bad.any()),
        f"{key}.lower",
        lambda: _listed(lower),
        lambda: f"<= upper = {_listed(upper)} in every component",
    )


def _check_waypoint(m: Mission, i: int, w: Waypoint) -> None:
    key = f"[[waypoints]][{i}]"
    _check(0 <= w.time <= m.tf, f"{key}.time", w.time, f"a time in [0, tf = {m.tf}] s")
    pos = np.asarray(w.position)
    _check(pos.shape == (3,), f"{key}.position", pos.tolist, "3 components")
    fixed = ~np.isnan(pos)
    _check(
        bool(fixed.any()),
        f"{key}.position",
        lambda: _listed(pos),
        "a fixed component",
    )
    _check(
        not bool(np.isinf(pos).any()),
        f"{key}.position",
        lambda: _listed(pos),
        "finite or free",
    )
    inside = (m.room_lower[fixed] <= pos[fixed]) & (pos[fixed] <= m.room_upper[fixed])
    _check(
        bool(inside.all()),
        f"{key}.position",
        lambda: _listed(pos),
        lambda: f"inside the room {_listed(m.room_lower)} .. {_listed(m.room_upper)}",
    )


def _check_corridor(m: Mission, i: int, c: Corridor) -> None:
    key = f"[[corridors]][{i}]"
    _check(0 <= c.start <= m.tf, f"{key}.start", c.start, f"in [0, tf = {m.tf}] s")
    _check(c.start <= c.end <= m.tf, f"{key}.end", c.end, f"in [start, tf = {m.tf}] s")
    _check_bounds(key, np.asarray(c.lower), np.asarray(c.upper))
