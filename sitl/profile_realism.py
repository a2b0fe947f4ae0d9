"""A profile's ``[realism.*]`` tables: the parameters of each realism effect.

Which effects are on is `sitl.physics.realism.Realism`; what they are made
of is here, read from the profile with a source per number (see
``sitl/profiles/cf21.toml``). Units are in the key names, SI except the
firmware's own (counts).
"""

from __future__ import annotations

from dataclasses import dataclass

from protocol.config_file import TableReader


@dataclass(frozen=True)
class FirmwareSemantics:
    """Tick-level firmware behaviour (effect ``firmware``; crazyflie.md §14b, §14.3).

    Attributes:
        attitude_dt_s: the time step the angle PID integrates and
            differentiates with, s (FW-2014: 1/500 while it runs at 250 Hz).
        thrust_latched: the actuator thrust is taken from the setpoint only
            on attitude ticks and held between them.
        rate_reset_to_zero: a reset sets the rate PIDs' previous measurement
            to 0 (not to the current gyro).
        float32: the PIDs and the yaw target are computed in single
            precision, as the firmware's ``float`` arithmetic does.
    """

    attitude_dt_s: float
    thrust_latched: bool
    rate_reset_to_zero: bool
    float32: bool


@dataclass(frozen=True)
class BatteryParams:
    """A 1S LiPo (effect ``battery``).

    Attributes:
        capacity_mah: charge of a full cell, mAh.
        internal_resistance_ohm: series resistance, ohm.
        soc: state-of-charge points of the open-circuit curve, 0 ... 1,
            increasing.
        open_circuit_v: open-circuit voltage at those points, V.
        initial_soc: state of charge at boot, 0 ... 1.
        hover_current_a: current of the four motors at hover thrust, A.
        base_current_a: current of the electronics, motors off, A.
        map_reference_v: supply voltage at which the profile's thrust map
            holds, V (an uncompensated motor's thrust scales with
            (V / map_reference_v)^2).
    """

    capacity_mah: float
    internal_resistance_ohm: float
    soc: tuple[float, ...]
    open_circuit_v: tuple[float, ...]
    initial_soc: float
    hover_current_a: float
    base_current_a: float
    map_reference_v: float


@dataclass(frozen=True)
class ThrustCompensation:
    """The firmware's battery-compensated thrust (effect ``thrust``; §9).

    Attributes:
        thrust_max_n: a motor command of 65535 means this thrust, N.
        thrust_min_n: below this thrust the motor gets 0, N.
        voltage_thrust_n: (c0, c1, c2, c3) of one motor's thrust against its
            voltage, F = c0 + c1 v + c2 v^2 + c3 v^3, N, v in V.
        filter_gain: per-1 kHz-tick gain of the supply-voltage low-pass.
        filter_start_v: the low-pass's value at boot, V.
    """

    thrust_max_n: float
    thrust_min_n: float
    voltage_thrust_n: tuple[float, float, float, float]
    filter_gain: float
    filter_start_v: float


@dataclass(frozen=True)
class AeroParams:
    """Rotor aerodynamics (effects ``drag``, ``rotor-lag``, ``ground-effect``).

    Attributes:
        rotor_drag_kg_per_rad: (Kx, Ky, Kz) of F = -K (sum w_i) v_body,
            kg/rad.
        thrust_coefficient_n_s2: kf of F = kf w^2 per rotor, N/(rad/s)^2.
        rotor_radius_m: propeller radius, m.
        rotor_height_m: rotor plane above the ground when landed, m.
    """

    rotor_drag_kg_per_rad: tuple[float, float, float]
    thrust_coefficient_n_s2: float
    rotor_radius_m: float
    rotor_height_m: float


@dataclass(frozen=True)
class LabLatency:
    """A real lab's latencies (effect ``latency``), applied where none is asked for.

    Attributes:
        mocap_latency_s: motion capture, sample to delivery, s.
        link_latency_s: radio link, one way, s.
    """

    mocap_latency_s: float
    link_latency_s: float


@dataclass(frozen=True)
class ImuParams:
    """The IMU's noise and residual bias (effect ``estimator``).

    Attributes:
        gyro_noise_deg_s_rt_hz: gyro white-noise density, (deg/s)/sqrt(Hz).
        gyro_bias_deg_s: residual gyro bias bound per axis, deg/s.
        acc_noise_g_rt_hz: accelerometer noise density, g/sqrt(Hz).
        acc_bias_g: residual accelerometer bias bound per axis, g.
    """

    gyro_noise_deg_s_rt_hz: float
    gyro_bias_deg_s: float
    acc_noise_g_rt_hz: float
    acc_bias_g: float


@dataclass(frozen=True)
class EstimatorParams:
    """The onboard attitude estimator (Mahony; effect ``estimator``).

    Attributes:
        rate_hz: update rate, Hz (a divisor of the main loop rate).
        two_kp: twice the proportional gain.
        two_ki: twice the integral gain.
    """

    rate_hz: int
    two_kp: float
    two_ki: float


@dataclass(frozen=True)
class RealismParams:
    """Every effect's parameters; ``compensation`` is None without it (FW-2014)."""

    firmware: FirmwareSemantics
    battery: BatteryParams
    compensation: ThrustCompensation | None
    aero: AeroParams
    lab: LabLatency
    imu: ImuParams
    estimator: EstimatorParams


def realism_params(t: TableReader) -> RealismParams:
    """Read the ``[realism]`` table (errors name file, key, value, expectation)."""
    t.allow("firmware", "battery", "thrust_compensation", "aero", "lab", "imu",
            "estimator")  # fmt: skip
    comp = None
    if "thrust_compensation" in t:
        comp = _compensation(t.table("thrust_compensation"))
    return RealismParams(
        firmware=_firmware(t.table("firmware")),
        battery=_battery(t.table("battery")),
        compensation=comp,
        aero=_aero(t.table("aero")),
        lab=_lab(t.table("lab")),
        imu=_imu(t.table("imu")),
        estimator=_estimator(t.table("estimator")),
    )


def _firmware(t: TableReader) -> FirmwareSemantics:
    t.allow("attitude_dt_s", "thrust_latched", "rate_reset_to_zero",
            "float32")  # fmt: skip
    return FirmwareSemantics(
        attitude_dt_s=t.number("attitude_dt_s", positive=True, high=1.0),
        thrust_latched=t.boolean("thrust_latched"),
        rate_reset_to_zero=t.boolean("rate_reset_to_zero"),
        float32=t.boolean("float32"),
    )


def _battery(t: TableReader) -> BatteryParams:
    t.allow("capacity_mah", "internal_resistance_ohm", "soc", "open_circuit_v",
            "initial_soc", "hover_current_a", "base_current_a",
            "map_reference_v")  # fmt: skip
    soc = t.numbers("soc", None, increasing=True)
    if len(soc) < 2 or soc[0] < 0.0 or soc[-1] > 1.0:
        t.fail("soc", list(soc), "at least 2 increasing points in [0, 1]")
    ocv = t.numbers("open_circuit_v", len(soc), positive=True)
    if any(b < a for a, b in zip(ocv, ocv[1:], strict=False)):
        t.fail("open_circuit_v", list(ocv), "non-decreasing voltages")
    return BatteryParams(
        capacity_mah=t.number("capacity_mah", positive=True),
        internal_resistance_ohm=t.number("internal_resistance_ohm", low=0.0),
        soc=soc,
        open_circuit_v=ocv,
        initial_soc=t.number("initial_soc", low=soc[0], high=soc[-1]),
        hover_current_a=t.number("hover_current_a", positive=True),
        base_current_a=t.number("base_current_a", low=0.0),
        map_reference_v=t.number("map_reference_v", positive=True),
    )


def _compensation(t: TableReader) -> ThrustCompensation:
    t.allow("thrust_max_n", "thrust_min_n", "voltage_thrust_n", "filter_gain",
            "filter_start_v")  # fmt: skip
    fmax = t.number("thrust_max_n", positive=True)
    c = t.numbers("voltage_thrust_n", 4)
    return ThrustCompensation(
        thrust_max_n=fmax,
        thrust_min_n=t.number("thrust_min_n", low=0.0, high=fmax),
        voltage_thrust_n=(c[0], c[1], c[2], c[3]),
        filter_gain=t.number("filter_gain", positive=True, high=1.0),
        filter_start_v=t.number("filter_start_v", positive=True),
    )


def _aero(t: TableReader) -> AeroParams:
    t.allow("rotor_drag_kg_per_rad", "thrust_coefficient_n_s2", "rotor_radius_m",
            "rotor_height_m")  # fmt: skip
    k = t.numbers("rotor_drag_kg_per_rad", 3)
    if min(k) < 0.0:
        t.fail("rotor_drag_kg_per_rad", list(k), "numbers >= 0")
    return AeroParams(
        rotor_drag_kg_per_rad=(k[0], k[1], k[2]),
        thrust_coefficient_n_s2=t.number("thrust_coefficient_n_s2", positive=True),
        rotor_radius_m=t.number("rotor_radius_m", positive=True),
        rotor_height_m=t.number("rotor_height_m", low=0.0),
    )


def _lab(t: TableReader) -> LabLatency:
    t.allow("mocap_latency_s", "link_latency_s")
    return LabLatency(
        mocap_latency_s=t.number("mocap_latency_s", low=0.0, high=1.0),
        link_latency_s=t.number("link_latency_s", low=0.0, high=1.0),
    )


def _imu(t: TableReader) -> ImuParams:
    t.allow("gyro_noise_deg_s_rt_hz", "gyro_bias_deg_s", "acc_noise_g_rt_hz",
            "acc_bias_g")  # fmt: skip
    return ImuParams(
        gyro_noise_deg_s_rt_hz=t.number("gyro_noise_deg_s_rt_hz", low=0.0, high=1.0),
        gyro_bias_deg_s=t.number("gyro_bias_deg_s", low=0.0, high=10.0),
        acc_noise_g_rt_hz=t.number("acc_noise_g_rt_hz", low=0.0, high=0.1),
        acc_bias_g=t.number("acc_bias_g", low=0.0, high=0.5),
    )


def _estimator(t: TableReader) -> EstimatorParams:
    t.allow("rate_hz", "two_kp", "two_ki")
    return EstimatorParams(
        rate_hz=t.integer("rate_hz", low=1, high=1000),
        two_kp=t.number("two_kp", low=0.0, high=100.0),
        two_ki=t.number("two_ki", low=0.0, high=100.0),
    )
