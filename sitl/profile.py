"""Vehicle profiles: one emulated Crazyflie (airframe, motors, firmware) as data.

A profile is a TOML file in ``sitl/profiles/`` (or anywhere, by path) read
into a frozen `Profile`. Every number carries its unit in its key name and
its public source in a comment of the file; see
``sitl/profiles/cf21.toml`` for the format. Units are SI except where the
firmware works in its own units: PID gains in the firmware's degrees,
deg/s and motor counts, thrust setpoints and motor commands in integer
counts (0 ... 65535).

Every error names the file, the key, the value and what was expected, e.g.
``cf21.toml: [airframe].mass_kg = -1: expected a number > 0``
(`protocol.config_file` reads and checks the tables).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from protocol.config_file import InputError, TableReader, read_toml
from protocol.frames import GRAVITY_M_S2
from sitl.profile_realism import RealismParams, realism_params

CONFIGURATIONS = ("plus", "x")
"""Motor layouts: "+" (CF1.0, FW-2014) and "X" (CF2.x)."""
MIXERS = ("plus-2014", "x-legacy")
"""Power distributions: see `sitl.mixer`."""
THRUST_MODELS = ("table", "quadratic")
"""Per-motor command -> thrust maps: see `sitl.thrust_map`."""
D_TERMS = ("error", "measurement")
"""What the PID D term differentiates (FW-2014: error; FW: measurement)."""
YAW_MODES = ("rate", "angle")
"""Yaw-rate setpoint handling (FW-2014: straight to the rate PID; FW: angle)."""
WATCHDOGS = ("commander-2014", "supervisor")
"""Setpoint-timeout behaviour (FW-2014 commander; FW supervisor since 2023)."""


class ProfileError(InputError):
    """A profile value is missing, mistyped or out of range.

    Arguments and attributes as `protocol.config_file.InputError`: ``key``
    (e.g. ``[airframe].mass_kg``), ``value`` (None when missing),
    ``expected`` and ``source`` (the file name, or the profile name asked
    for).
    """


@dataclass(frozen=True)
class PidGains:
    """One firmware PID loop.

    Units follow the loop: angle loops take degrees and give deg/s; rate
    loops take deg/s and give motor counts.

    Attributes:
        kp: proportional gain (output units per input unit).
        ki: integral gain (output units per input unit·s).
        kd: derivative gain (output units per input unit/s).
        kff: feed-forward gain on the desired value (0 in every profile).
        integral_limit: clamp of the error integral ∫e dt, applied before
            ``ki`` (input unit·s); 0 means no clamp.
        output_limit: clamp of the total output; 0 means unlimited.
    """

    kp: float
    ki: float
    kd: float
    kff: float = 0.0
    integral_limit: float = 0.0
    output_limit: float = 0.0


@dataclass(frozen=True)
class Airframe:
    """Rigid-body parameters, body frame FLU.

    Attributes:
        mass_kg: total mass, kg.
        inertia_kg_m2: principal moments (Jxx, Jyy, Jzz) about the body
            axes, kg m^2 (diagonal inertia).
        arm_m: centre-to-motor distance, m.
        configuration: "plus" or "x" (motor layout, `sitl.mixer`).
        linear_drag_n_s_per_m: isotropic linear drag, world frame,
            F = -c v, N/(m/s).
        crash_speed_m_s: a touchdown faster than this (vertical) counts as
            a crash, m/s.
    """

    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]
    arm_m: float
    configuration: str
    linear_drag_n_s_per_m: float
    crash_speed_m_s: float


@dataclass(frozen=True)
class ThrustMap:
    """Per-motor command -> thrust (and yaw torque) of one motor and propeller.

    Attributes:
        model: "table" (piecewise linear in ``table_command`` /
            ``table_thrust_n``) or "quadratic" (``quadratic_n``).
        command_max: largest motor command, counts (65535).
        torque_per_thrust_m: yaw reaction torque per newton of thrust, m.
        table_command: commands of the table points, counts, increasing.
        table_thrust_n: thrust of ONE motor at those commands, N.
        quadratic_n: (a, b, c) of F = a u^2 + b u + c, N, u in counts.
    """

    model: str
    command_max: int
    torque_per_thrust_m: float
    table_command: tuple[float, ...] = ()
    table_thrust_n: tuple[float, ...] = ()
    quadratic_n: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class LoopRates:
    """Onboard loop rates; each divides the one above it.

    Attributes:
        main_hz: stabilizer loop, Hz (divides the 1000 Hz physics rate).
        attitude_hz: angle PID, Hz.
        rate_hz: rate PID, Hz.
        supervisor_hz: setpoint-timeout and tumble checks, Hz.
    """

    main_hz: int
    attitude_hz: int
    rate_hz: int
    supervisor_hz: int


@dataclass(frozen=True)
class ControllerParams:
    """The PID attitude cascade.

    Attributes:
        roll_rate, pitch_rate, yaw_rate: rate loops (deg/s -> counts).
        roll_angle, pitch_angle: angle loops (deg -> deg/s).
        yaw_angle: yaw angle loop (deg -> deg/s); ``None`` when the yaw
            rate goes straight to the rate loop.
        d_term: "error" or "measurement".
        yaw_mode: "rate" or "angle" (integrate the yaw-rate setpoint).
        rate_output_limit: saturation of the rate outputs, counts (32767).
        gyro_lowpass_hz: 2nd-order Butterworth cutoff on the gyro at the
            main-loop rate, Hz; 0 means no filter.
    """

    roll_rate: PidGains
    pitch_rate: PidGains
    yaw_rate: PidGains
    roll_angle: PidGains
    pitch_angle: PidGains
    yaw_angle: PidGains | None
    d_term: str
    yaw_mode: str
    rate_output_limit: int
    gyro_lowpass_hz: float


@dataclass(frozen=True)
class CommanderParams:
    """Setpoint handling, thrust rules and the setpoint watchdog.

    Attributes:
        thrust_min: smallest raw setpoint thrust that reaches the
            controller, counts; any smaller raw thrust becomes 0.
        thrust_max: cap of the setpoint thrust, counts.
        thrust_lock: thrust is 0 after boot until a thrust == 0 packet.
        watchdog: "commander-2014" or "supervisor".
        level_out_s: setpoint age after which roll = pitch = yaw rate = 0
            with the thrust kept, s.
        shutdown_s: setpoint age after which the motors stop, s.
    """

    thrust_min: int
    thrust_max: int
    thrust_lock: bool
    watchdog: str
    level_out_s: float
    shutdown_s: float


@dataclass(frozen=True)
class MixerParams:
    """Power distribution (`sitl.mixer`).

    Attributes:
        kind: "plus-2014" (per-motor clip) or "x-legacy" (halving and the
            cap rule).
        idle_command: floor of every motor command while the motors run,
            counts.
    """

    kind: str
    idle_command: int


@dataclass(frozen=True)
class TumbleParams:
    """The supervisor's tumble check on the accelerometer (specific force, g).

    Attributes:
        enabled: the check exists in this firmware.
        tilt_acc_z_g: body-z specific force below which the vehicle is
            tilted (about 60° when at rest), g.
        tilt_time_s: tilted for longer than this -> tumbled, s.
        upside_down_acc_z_g: body-z specific force below which it is
            upside down, g.
        upside_down_time_s: upside down for longer than this -> tumbled, s.
        free_fall_g: |specific force| below this on all axes is free fall,
            which resets the timers, g.
    """

    enabled: bool
    tilt_acc_z_g: float = 0.5
    tilt_time_s: float = 1.0
    upside_down_acc_z_g: float = -0.2
    upside_down_time_s: float = 0.1
    free_fall_g: float = 0.1


@dataclass(frozen=True)
class Profile:
    """One emulated vehicle: airframe, motors and onboard firmware.

    Attributes:
        name: short name ("cf21").
        description: one line.
        firmware: firmware version or commit the behaviour follows.
        airframe: rigid body.
        thrust_map: per-motor command -> thrust.
        motor_time_constant_s: first-order lag of each motor's thrust, s.
        rates: onboard loop rates.
        controller: attitude cascade.
        commander: setpoint rules and watchdog.
        mixer: power distribution.
        tumble: tumble detector.
        realism: the realism effects' parameters (`sitl.profile_realism`);
            which are on is `sitl.physics.realism.Realism`.
        source: the file it was read from.
    """

    name: str
    description: str
    firmware: str
    airframe: Airframe
    thrust_map: ThrustMap
    motor_time_constant_s: float
    rates: LoopRates
    controller: ControllerParams
    commander: CommanderParams
    mixer: MixerParams
    tumble: TumbleParams
    realism: RealismParams
    source: str = ""

    @property
    def weight_n(self) -> float:
        """Weight m·g, N (g = `protocol.frames.GRAVITY_M_S2`, 9.81 m/s^2)."""
        return self.airframe.mass_kg * GRAVITY_M_S2


def profile_names() -> list[str]:
    """Names of the profiles that ship with the package."""
    folder = resources.files("sitl") / "profiles"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_profile(name_or_path: str | Path) -> Profile:
    """Read a shipped profile by name ("cf1-2014", "cf21") or a TOML file.

    Raises:
        ProfileError: unknown name, unreadable file or any invalid value
            (the message names file, key, value and expectation).
    """
    path = Path(name_or_path)
    if not path.exists() and path.parent == Path(".") and path.suffix == "":
        shipped = resources.files("sitl") / "profiles" / f"{path.name}.toml"
        if not shipped.is_file():
            names = ", ".join(profile_names())
            name = str(name_or_path)
            raise ProfileError("profile", name, names, source=name)
        path = Path(str(shipped))
    data = read_toml(path, ProfileError)
    return _profile_from_dict(TableReader(data, source=path.name, error=ProfileError))


def _profile_from_dict(root: TableReader) -> Profile:
    root.allow(
        "name",
        "description",
        "firmware",
        "airframe",
        "motors",
        "loops",
        "controller",
        "commander",
        "mixer",
        "tumble",
        "realism",
    )
    motors = root.table("motors")
    return Profile(
        name=root.string("name"),
        description=root.string("description"),
        firmware=root.string("firmware"),
        airframe=_airframe(root.table("airframe")),
        thrust_map=_thrust_map(motors),
        motor_time_constant_s=motors.number("time_constant_s", low=0.0),
        rates=_rates(root.table("loops")),
        controller=_controller(root.table("controller")),
        commander=_commander(root.table("commander")),
        mixer=_mixer(root.table("mixer")),
        tumble=_tumble(root.table("tumble")),
        realism=realism_params(root.table("realism")),
        source=root.source,
    )


def _airframe(t: TableReader) -> Airframe:
    t.allow(
        "mass_kg",
        "inertia_kg_m2",
        "arm_m",
        "configuration",
        "linear_drag_n_s_per_m",
        "crash_speed_m_s",
    )
    inertia = t.numbers("inertia_kg_m2", 3, positive=True)
    return Airframe(
        mass_kg=t.number("mass_kg", positive=True),
        inertia_kg_m2=(inertia[0], inertia[1], inertia[2]),
        arm_m=t.number("arm_m", positive=True),
        configuration=t.choice("configuration", CONFIGURATIONS),
        linear_drag_n_s_per_m=t.number("linear_drag_n_s_per_m", low=0.0, default=0.0),
        crash_speed_m_s=t.number("crash_speed_m_s", positive=True),
    )


def _thrust_map(t: TableReader) -> ThrustMap:
    t.allow(
        "time_constant_s",
        "thrust_model",
        "command_max",
        "torque_per_thrust_m",
        "table_command",
        "table_total_thrust_n",
        "quadratic_n",
    )
    model = t.choice("thrust_model", THRUST_MODELS)
    command_max = t.integer("command_max", low=1, high=65535)
    torque = t.number("torque_per_thrust_m", low=0.0)
    if model == "quadratic":
        a, b, c = t.numbers("quadratic_n", 3)
        return ThrustMap(model, command_max, torque, quadratic_n=(a, b, c))
    command = t.numbers("table_command", None, positive=True, increasing=True)
    total = t.numbers(
        "table_total_thrust_n", len(command), positive=True, increasing=True
    )
    if len(command) < 2:
        t.fail("table_command", list(command), "at least 2 points")
    if command[-1] > command_max:
        t.fail("table_command", command[-1], f"<= command_max = {command_max}")
    per_motor = tuple(f / 4.0 for f in total)  # all four motors at the same u
    return ThrustMap(model, command_max, torque, command, per_motor)


def _rates(t: TableReader) -> LoopRates:
    t.allow("main_hz", "attitude_hz", "rate_hz", "supervisor_hz")
    main = t.integer("main_hz", low=1, high=1000)
    if 1000 % main:
        t.fail("main_hz", main, "a divisor of the 1000 Hz physics rate")
    rates = {}
    for key in ("attitude_hz", "rate_hz", "supervisor_hz"):
        hz = t.integer(key, low=1, high=main)
        if main % hz:
            t.fail(key, hz, f"a divisor of main_hz = {main}")
        rates[key] = hz
    return LoopRates(main, **rates)


_LOOPS = ("roll_rate", "pitch_rate", "yaw_rate", "roll_angle", "pitch_angle")


def _controller(t: TableReader) -> ControllerParams:
    t.allow(
        *_LOOPS,
        "yaw_angle",
        "d_term",
        "yaw_mode",
        "rate_output_limit",
        "gyro_lowpass_hz",
    )
    yaw_mode = t.choice("yaw_mode", YAW_MODES)
    gains = {name: _gains(t.table(name)) for name in _LOOPS}
    if yaw_mode == "angle":
        yaw_angle = _gains(t.table("yaw_angle"))
    elif "yaw_angle" in t:
        t.fail("yaw_angle", t.get("yaw_angle"), 'no yaw angle loop: yaw_mode = "rate"')
    return ControllerParams(
        **gains,
        yaw_angle=yaw_angle if yaw_mode == "angle" else None,
        d_term=t.choice("d_term", D_TERMS),
        yaw_mode=yaw_mode,
        rate_output_limit=t.integer("rate_output_limit", low=1, high=32767),
        gyro_lowpass_hz=t.number("gyro_lowpass_hz", low=0.0),
    )


def _gains(t: TableReader) -> PidGains:
    t.allow("kp", "ki", "kd", "kff", "integral_limit", "output_limit")
    return PidGains(
        kp=t.number("kp", low=0.0),
        ki=t.number("ki", low=0.0),
        kd=t.number("kd", low=0.0),
        kff=t.number("kff", low=0.0, default=0.0),
        integral_limit=t.number("integral_limit", low=0.0),
        output_limit=t.number("output_limit", low=0.0, default=0.0),
    )


def _commander(t: TableReader) -> CommanderParams:
    t.allow(
        "thrust_min",
        "thrust_max",
        "thrust_lock",
        "watchdog",
        "level_out_s",
        "shutdown_s",
    )
    thrust_max = t.integer("thrust_max", low=1, high=65535)
    level_out = t.number("level_out_s", positive=True)
    shutdown = t.number("shutdown_s", positive=True)
    if shutdown <= level_out:
        t.fail("shutdown_s", shutdown, f"> level_out_s = {level_out}")
    return CommanderParams(
        thrust_min=t.integer("thrust_min", low=1, high=thrust_max),
        thrust_max=thrust_max,
        thrust_lock=t.boolean("thrust_lock"),
        watchdog=t.choice("watchdog", WATCHDOGS),
        level_out_s=level_out,
        shutdown_s=shutdown,
    )


def _mixer(t: TableReader) -> MixerParams:
    t.allow("kind", "idle_command")
    return MixerParams(
        kind=t.choice("kind", MIXERS),
        idle_command=t.integer("idle_command", low=0, high=65535),
    )


def _tumble(t: TableReader) -> TumbleParams:
    t.allow(
        "enabled",
        "tilt_acc_z_g",
        "tilt_time_s",
        "upside_down_acc_z_g",
        "upside_down_time_s",
        "free_fall_g",
    )
    if not t.boolean("enabled"):
        return TumbleParams(enabled=False)
    return TumbleParams(
        enabled=True,
        tilt_acc_z_g=t.number("tilt_acc_z_g"),
        tilt_time_s=t.number("tilt_time_s", positive=True),
        upside_down_acc_z_g=t.number("upside_down_acc_z_g"),
        upside_down_time_s=t.number("upside_down_time_s", positive=True),
        free_fall_g=t.number("free_fall_g", positive=True),
    )
