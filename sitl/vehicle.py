"""One emulated Crazyflie: rigid body + motors + onboard firmware, in 1 ms ticks.

The MAVLink server codes against `Vehicle`. Each 1 ms physics tick:

1. if a stabilizer tick is due (every 1000/``main_hz`` physics ticks): the
   firmware runs, in its order (crazyflie.md §2): sensors (true body rate
   through the gyro low-pass; attitude from an ideal estimator), commander
   and supervisor (`sitl.firmware.commander`), controller
   (`sitl.firmware.attitude_controller`), power distribution
   (`sitl.firmware.mixer`); the motor commands are then held until the
   next stabilizer tick;
2. the rigid body advances 1 ms (`sitl.physics.dynamics`) with the
   commanded thrusts (`sitl.firmware.thrust_map`) through the motor lag.

Frames: world x, y horizontal, z up; body FLU; ``q_world_body`` =
[w, x, y, z]. SI units, except the firmware's own: setpoint fields (deg,
deg/s, counts) and motor commands (counts).

``realism`` (`sitl.physics.realism.Realism`, all off by default: the
idealised vehicle) adds the profile's ``[realism.*]`` effects: the
firmware's tick semantics (``firmware``), the battery-compensated thrust
(``thrust``), a LiPo that sags and drains (``battery``: it is read at the
start of each stabilizer tick, the firmware low-passes it for the
compensation, the motors see it), the rotor effects of
`sitl.physics.dynamics` (``drag``, ``rotor-lag``, ``ground-effect``) and an
onboard attitude estimator (``estimator``: `sitl.physics.imu` samples the
gyro and accelerometer with noise and bias at the main-loop rate, the gyro
goes through the low-pass to the controller, and
`sitl.firmware.attitude_estimator` fuses both; the controller and the
attitude telemetry read its estimate).

``set_motors_enabled(False)`` is the emulator's "disarmed": motor commands
are forced to 0 after the mixer, whatever the setpoints (the firmware does
not know; its PIDs still run and see thrust as commanded). A Crazyflie
auto-arms, so a new `Vehicle` starts with the motors enabled.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import replace

from sitl.firmware.attitude_controller import AttitudeController
from sitl.firmware.attitude_estimator import MahonyEstimator
from sitl.firmware.battery_compensation import CompensatedThrust, UncompensatedThrust
from sitl.firmware.commander import Commander, CommanderState, LegacySetpoint
from sitl.firmware.mixer import mix_plus_2014, mix_x_legacy, motor_layout
from sitl.firmware.pid import LowPass2
from sitl.firmware.thrust_map import thrust_function
from sitl.physics.battery import Battery
from sitl.physics.dynamics import RigidBody
from sitl.physics.imu import Imu
from sitl.physics.realism import Realism
from sitl.profile import Profile

_DEG = 180.0 / math.pi


class Vehicle:
    """A Crazyflie-like vehicle core: setpoints in, physics and telemetry out."""

    DT = 0.001
    """Physics tick, s."""

    def __init__(
        self,
        profile: Profile,
        position_world: Sequence[float] = (0.0, 0.0, 0.0),
        yaw_world: float = 0.0,
        seed: int | None = None,
        attitude_noise_rad: float = 0.0,
        realism: Realism | None = None,
        battery_soc: float | None = None,
    ):
        """Boot a vehicle at rest, level, motors stopped.

        Args:
            profile: the vehicle (`sitl.profile.load_profile`).
            position_world: start position, m (z <= 0: on the ground).
            yaw_world: start heading, rad (counter-clockwise from world +x).
            seed: seed of the vehicle's random generator (sensor noise).
            attitude_noise_rad: standard deviation of white Gaussian noise on
                each Euler angle the controller sees, rad (0: an ideal
                estimate, the default).
            realism: the realism effects on (None: none, the ideal vehicle).
            battery_soc: the cell's state of charge at boot, 0 ... 1 (None:
                the profile's ``initial_soc``); with the ``battery`` effect.

        Raises:
            ValueError: ``battery_soc`` outside the profile's charge table.
        """
        self.profile = profile
        air = profile.airframe
        self._layout = motor_layout(air.configuration, air.arm_m)
        self._body = RigidBody(
            air,
            self._layout,
            profile.thrust_map.torque_per_thrust_m,
            profile.motor_time_constant_s,
            self.DT,
        )
        half = 0.5 * yaw_world
        q = (math.cos(half), 0.0, 0.0, math.sin(half))
        self._body.set_state(tuple(position_world), (0.0, 0.0, 0.0), q)
        self._thrust_n = thrust_function(profile.thrust_map)
        self.realism = realism = realism or Realism()
        semantics = profile.realism.firmware if realism.firmware else None
        self._controller = AttitudeController(
            profile.controller, profile.rates, semantics
        )
        self._setup_power(realism, battery_soc)
        self._setup_aero(realism)
        self._commander = Commander(profile)
        rates = profile.rates
        self._main_div = 1000 // rates.main_hz
        cutoff = profile.controller.gyro_lowpass_hz
        self._gyro_lpf = None
        if cutoff > 0.0:
            self._gyro_lpf = tuple(LowPass2(rates.main_hz, cutoff) for _ in range(3))
        self._mixer_plus = profile.mixer.kind == "plus-2014"
        self._idle = profile.mixer.idle_command
        self._accel = self._body.specific_force_body_g
        self._tick = 0
        self._step = 0  # the firmware's stabilizer step counter
        self._gyro = (0.0, 0.0, 0.0)  # deg/s, FLU, filtered
        self._motors = (0, 0, 0, 0)
        self._targets = (0.0, 0.0, 0.0, 0.0)
        self._motors_enabled = True
        self._last_setpoint: LegacySetpoint | None = None
        self.rng = random.Random(seed)
        self._attitude_noise_deg = attitude_noise_rad * _DEG
        self._setup_estimator(realism)

    def _setup_power(self, realism: Realism, soc: float | None) -> None:
        """The supply (battery or constant) and the command -> thrust path."""
        p = self.profile
        bat = p.realism.battery
        if soc is not None:
            if not bat.soc[0] <= soc <= bat.soc[-1]:
                raise ValueError(f"battery state of charge = {soc!r}: expected "
                                 f"{bat.soc[0]:g} ... {bat.soc[-1]:g}")  # fmt: skip
            bat = replace(bat, initial_soc=soc)
        self._supply_v = bat.map_reference_v
        self._battery = None
        if realism.battery:
            self._battery = Battery(bat, p.weight_n / 4.0)
            self._supply_v = self._battery.voltage_v
        self._compensation = None
        self._power: CompensatedThrust | UncompensatedThrust | None = None
        if realism.thrust and p.realism.compensation is not None:
            self._compensation = CompensatedThrust(
                p.realism.compensation, p.rates.main_hz
            )
            self._power = self._compensation
        elif realism.battery:
            self._power = UncompensatedThrust(self._thrust_n, bat.map_reference_v)

    def _setup_estimator(self, realism: Realism) -> None:
        self._imu = self._estimator = None
        if not realism.estimator:
            return
        p = self.profile
        main = p.rates.main_hz
        self._imu = Imu(p.realism.imu, main, self.rng)
        est = p.realism.estimator
        self._estimator_div = max(1, round(main / est.rate_hz))
        self._estimator = MahonyEstimator(
            est.two_kp, est.two_ki, main / self._estimator_div, self.q_world_body
        )

    def _setup_aero(self, realism: Realism) -> None:
        aero = self.profile.realism.aero
        if realism.drag or realism.rotor_lag or realism.ground_effect:
            self._body.set_aero(
                aero.thrust_coefficient_n_s2,
                speed_lag=realism.rotor_lag,
                ground_effect=(aero.rotor_radius_m, aero.rotor_height_m)
                if realism.ground_effect
                else None,
                rotor_drag_kg_per_rad=aero.rotor_drag_kg_per_rad
                if realism.drag
                else None,
            )

    # -- inputs -------------------------------------------------------------

    def set_setpoint(self, sp: LegacySetpoint) -> None:
        """A legacy RPYT packet arrives now (vehicle time `t`)."""
        self._commander.receive(sp, self._tick)
        self._last_setpoint = sp

    def crash(self) -> None:
        """Latch a crash from outside (a collision): motors cut, arming refused.

        The vehicle falls from where it is; `crashed` stays True.
        """
        self._body.crashed = True
        self._motors_enabled = False

    def set_motors_enabled(self, enabled: bool) -> None:
        """Enable (armed) or force to 0 (disarmed) the four motor commands."""
        self._motors_enabled = bool(enabled)

    def step(
        self, n: int = 1, external_force_world: Sequence[float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Advance ``n`` ticks of 1 ms.

        Args:
            n: number of ticks.
            external_force_world: a force on the body's centre of mass,
                world frame, N, held over the ``n`` ticks (wind, a tether).
        """
        ex, ey, ez = (float(c) for c in external_force_world)
        body_step = self._body.step
        main_div = self._main_div
        for _ in range(n):
            if self._tick % main_div == 0:
                self._firmware_tick()
            f1, f2, f3, f4 = self._targets
            body_step(f1, f2, f3, f4, ex, ey, ez)
            self._tick += 1

    def set_state(
        self,
        position_world: Sequence[float],
        velocity_world: Sequence[float] = (0.0, 0.0, 0.0),
        q_world_body: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
        omega_body: Sequence[float] = (0.0, 0.0, 0.0),
        motor_thrusts_n: Sequence[float] | None = None,
    ) -> None:
        """Place the vehicle (an emulator hook for tests and scenarios).

        The firmware is not told: its filters and PIDs keep their state.

        Args:
            position_world: m (z <= 0: on the ground, lying flat).
            velocity_world: m/s.
            q_world_body: [w, x, y, z].
            omega_body: FLU, rad/s.
            motor_thrusts_n: the four motors' current (lagged) thrusts, N;
                ``None`` keeps them.
        """
        self._body.set_state(
            tuple(position_world),
            tuple(velocity_world),
            tuple(q_world_body),
            tuple(omega_body),
        )
        if motor_thrusts_n is not None:
            self._body.set_thrusts(tuple(motor_thrusts_n))

    # -- the firmware ---------------------------------------------------------

    def _firmware_tick(self) -> None:
        if self._battery is not None:
            thrusts = self._body.thrusts
            self._supply_v = self._battery.update(thrusts, self._main_div * self.DT)
        if self._compensation is not None:
            self._compensation.filter(self._supply_v)
        self._step += 1
        step = self._step
        body = self._body
        lpf = self._gyro_lpf
        gx, gy, gz = body.wx * _DEG, body.wy * _DEG, body.wz * _DEG
        if self._imu is not None:
            gx, gy, gz = self._imu.gyro((gx, gy, gz))
        if lpf is not None:
            gx = lpf[0].update(gx)
            gy = lpf[1].update(gy)
            gz = lpf[2].update(gz)
        gyro = self._gyro = (gx, gy, gz)
        if self._estimator is not None and step % self._estimator_div == 0:
            acc = self._imu.accelerometer(self._accel())
            self._estimator.update((gx / _DEG, gy / _DEG, gz / _DEG), acc)
        cmd = self._commander
        cmd.update(step, self._tick, self._motors, self._accel)
        thrust = cmd.thrust
        ctrl = self._controller
        attitude = (0.0, 0.0, 0.0)
        if ctrl.needs_attitude(step, thrust):
            attitude = self.attitude_estimate_deg()
        ctrl.update(step, thrust, (cmd.roll, cmd.pitch, cmd.yaw_rate), attitude, gyro)
        if thrust == 0 or not cmd.motors_allowed or not self._motors_enabled:
            self._motors = (0, 0, 0, 0)
            self._targets = (0.0, 0.0, 0.0, 0.0)
            return
        mix = mix_plus_2014 if self._mixer_plus else mix_x_legacy
        motors = self._motors = mix(
            ctrl.thrust, ctrl.roll_out, ctrl.pitch_out, ctrl.yaw_out, self._idle
        )
        if self._power is not None:
            f, v = self._power.thrust_n, self._supply_v
            self._targets = (f(motors[0], v), f(motors[1], v), f(motors[2], v),
                             f(motors[3], v))  # fmt: skip
            return
        f = self._thrust_n
        self._targets = (f(motors[0]), f(motors[1]), f(motors[2]), f(motors[3]))

    def attitude_estimate_deg(self) -> tuple[float, float, float]:
        """The estimator's roll, legacy pitch (nose up > 0), yaw, deg.

        Ideal, or the onboard estimator's (realism ``estimator``), plus white
        noise of ``attitude_noise_rad`` when configured.
        """
        if self._estimator is not None:
            out = self._estimator.euler_deg()
        else:
            roll, pitch, yaw = self.euler_world()
            out = (roll * _DEG, -pitch * _DEG, yaw * _DEG)
        sigma = self._attitude_noise_deg
        if sigma > 0.0:
            gauss = self.rng.gauss
            out = (out[0] + gauss(0.0, sigma), out[1] + gauss(0.0, sigma),
                   out[2] + gauss(0.0, sigma))  # fmt: skip
        return out

    # -- state ------------------------------------------------------------------

    @property
    def t(self) -> float:
        """Vehicle time since construction, s."""
        return self._tick * self.DT

    @property
    def position_world(self) -> tuple[float, float, float]:
        """Position, world, m."""
        b = self._body
        return (b.px, b.py, b.pz)

    @property
    def velocity_world(self) -> tuple[float, float, float]:
        """Velocity, world, m/s."""
        b = self._body
        return (b.vx, b.vy, b.vz)

    @property
    def accel_world(self) -> tuple[float, float, float]:
        """Acceleration over the last tick, world, m/s^2 (gravity included)."""
        b = self._body
        return (b.ax, b.ay, b.az)

    @property
    def q_world_body(self) -> tuple[float, float, float, float]:
        """Attitude [w, x, y, z], rotating body FLU vectors into the world."""
        b = self._body
        return (b.qw, b.qx, b.qy, b.qz)

    @property
    def q_world_body_reported(self) -> tuple[float, float, float, float]:
        """The attitude the vehicle reports: its estimator's, else the truth."""
        e = self._estimator
        return self.q_world_body if e is None else e.q_world_body

    @property
    def omega_body_reported(self) -> tuple[float, float, float]:
        """The body rate reported, FLU, rad/s: the filtered gyro, or the truth."""
        return self.omega_body if self._estimator is None else self.gyro_body_filtered

    @property
    def omega_body(self) -> tuple[float, float, float]:
        """True body rate, FLU, rad/s."""
        b = self._body
        return (b.wx, b.wy, b.wz)

    @property
    def gyro_body_filtered(self) -> tuple[float, float, float]:
        """The body rate the controller saw last (gyro low-pass), FLU, rad/s."""
        gx, gy, gz = self._gyro
        return (gx / _DEG, gy / _DEG, gz / _DEG)

    @property
    def specific_force_body_g(self) -> tuple[float, float, float]:
        """Ideal accelerometer reading, body FLU, g."""
        return self._body.specific_force_body_g()

    @property
    def motor_commands(self) -> tuple[int, int, int, int]:
        """Motor commands M1..M4 sent to the motors, counts (0 ... 65535)."""
        return self._motors

    @property
    def motor_thrusts_n(self) -> tuple[float, float, float, float]:
        """Actual thrust of M1..M4 (after the motor lag), N."""
        f = self._body.thrusts
        return (f[0], f[1], f[2], f[3])

    @property
    def battery_voltage_v(self) -> float | None:
        """The cell's terminal voltage, V; None without the ``battery`` effect."""
        return None if self._battery is None else self._battery.voltage_v

    @property
    def battery_remaining(self) -> float | None:
        """The cell's state of charge, 0 ... 1; None without the ``battery`` effect."""
        return None if self._battery is None else self._battery.soc

    @property
    def battery_current_a(self) -> float | None:
        """The current drawn, A; None without the ``battery`` effect."""
        return None if self._battery is None else self._battery.current_a

    def battery_telemetry(self) -> dict[str, float]:
        """The battery fields of `sitl.px4.telemetry.Snapshot` ({} without a model)."""
        b = self._battery
        if b is None:
            return {}
        consumed = (b.params.initial_soc - b.soc) * 3.6 * b.params.capacity_mah
        return {"battery_v": b.voltage_v, "battery_current_a": b.current_a,
                "battery_remaining": b.soc, "battery_consumed_c": consumed}  # fmt: skip

    @property
    def motors_enabled(self) -> bool:
        """Whether the emulator lets the motors run (`set_motors_enabled`)."""
        return self._motors_enabled

    @property
    def landed(self) -> bool:
        """On the ground, with less thrust (vertical) than weight."""
        return self._body.on_ground

    @property
    def commander_state(self) -> CommanderState:
        """What the commander / supervisor does with the setpoints."""
        return self._commander.state

    @property
    def thrust_locked(self) -> bool:
        """Thrust ignored until a thrust == 0 packet (profiles with a lock)."""
        return self._commander.thrust_locked

    @property
    def crashed(self) -> bool:
        """A touchdown was faster than the profile's crash speed (latched)."""
        return self._body.crashed

    @property
    def tumbled(self) -> bool:
        """The firmware's tumble detector stopped the motors (latched)."""
        return self._commander.state is CommanderState.TUMBLED

    @property
    def controller(self) -> AttitudeController:
        """The firmware's attitude controller: its PIDs and last outputs."""
        return self._controller

    @property
    def last_setpoint(self) -> LegacySetpoint | None:
        """The last packet received, as received (``None`` before any)."""
        return self._last_setpoint

    def euler_world(self) -> tuple[float, float, float]:
        """ZYX Euler angles of ``q_world_body``: (roll, pitch, yaw), rad.

        Roll about body x (> 0: right side down), pitch about body y (FLU:
        > 0 is nose **down**; the firmware's legacy pitch is its negative),
        yaw about world z (> 0: counter-clockwise from above).
        """
        b = self._body
        w, x, y, z = b.qw, b.qx, b.qy, b.qz
        roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
        s = 2.0 * (w * y - z * x)
        pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return roll, pitch, yaw
