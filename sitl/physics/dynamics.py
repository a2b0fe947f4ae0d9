"""6-DOF rigid-body quadrotor with motor lag and a ground plane, fixed 1 ms step.

Frames: world x, y horizontal, z up, gravity (0, 0, -9.81) m/s^2
(`protocol.frames.GRAVITY_M_S2`); body FLU (x forward, y left, z up).
``q_world_body`` = [w, x, y, z] rotates body vectors into the world. SI
units throughout.

One step of ``dt`` (`RigidBody.step`), in this order:

1. **Motor lag.** Each motor's thrust follows its commanded thrust with a
   first-order lag, discretised exactly:
   F += (F_cmd - F)(1 - exp(-dt/tau)) (tau = 0: instantaneous). The new
   thrusts are held over the step.
2. **Forces** (world): the sum of the motor thrusts along body +z,
   gravity, linear drag -c v, and an external force (wind, contact, ...).
   The acceleration ``a`` is held constant over the step and
   p += v dt + a dt^2/2, v += a dt: exact for constant acceleration (a
   free fall is exact to rounding).
3. **Torques** (body): roll/pitch from the thrusts at the motor positions
   (tau = r x F), yaw from each motor's reaction torque
   (`sitl.firmware.thrust_map.yaw_torque_n_m`). Euler's equations with the
   diagonal inertia, J w' = tau - w x (J w), advance w by one explicit step;
   the attitude then turns by the exact quaternion exponential of the step's
   mean body rate (w_k + w_k+1)/2 and is renormalised.
4. **Ground** (the plane z = 0): the vehicle never goes below it. On
   touchdown it stops dead (inelastic, friction stops any sliding) and
   lies flat: on its feet if body z pointed up, on its back otherwise,
   heading kept. It rests there (v = w = a = 0, attitude held) while the
   vertical component of thrust plus external force is below its weight;
   that is `RigidBody.on_ground` (the "landed" flag). A touchdown faster
   than ``crash_speed_m_s`` sets ``crashed`` (latched).

Realism effects (`RigidBody.set_aero`; off by default, `sitl.physics.realism`):

- ``rotor-lag``: step 1 lags each rotor's speed instead of its thrust:
  w_cmd = sqrt(F_cmd / kf), w += (w_cmd - w)(1 - exp(-dt/tau)), F = kf w^2;
- ``ground-effect``: every rotor's thrust (force and torques) is scaled by
  Cheeseman-Bennett's 1 / (1 - (R / 4 z)^2), z the rotor plane's height
  (body height + the rotor height when landed), floored at R / 2 (a gain of
  at most 4/3, where the formula leaves its range);
- ``drag``: FÖRSTER's rotor drag F = -K (sum of rotor speeds w_i) v_body
  (K diagonal, body frame; w_i = sqrt(F_i / kf)) joins the forces of step 2.
"""

from __future__ import annotations

import math

from protocol.frames import GRAVITY_M_S2
from sitl.firmware.mixer import MotorLayout
from sitl.profile import Airframe


class RigidBody:
    """Quadrotor state and its fixed-step integrator (plain floats, for speed).

    Attributes:
        px, py, pz: position, world, m.
        vx, vy, vz: velocity, world, m/s.
        ax, ay, az: acceleration over the last step, world, m/s^2 (0 at rest).
        qw, qx, qy, qz: attitude q_world_body.
        wx, wy, wz: body rate, FLU, rad/s.
        thrusts: the four motor thrusts M1..M4 after the lag, N.
        on_ground: resting on the ground (thrust cannot lift it).
        crashed: a touchdown was faster than the crash speed (latched).
        impact_speed: vertical speed of the last touchdown, m/s.
    """

    __slots__ = (
        "px", "py", "pz", "vx", "vy", "vz", "ax", "ay", "az",
        "qw", "qx", "qy", "qz", "wx", "wy", "wz",
        "thrusts", "on_ground", "crashed", "impact_speed",
        "dt", "mass", "jx", "jy", "jz", "drag", "crash_speed", "alpha",
        "rx", "ry", "yaw_k", "kf", "speed_lag", "omegas", "ground_r", "ground_h",
        "rotor_drag",
    )  # fmt: skip

    def __init__(
        self,
        airframe: Airframe,
        layout: MotorLayout,
        torque_per_thrust_m: float,
        motor_time_constant_s: float,
        dt: float = 0.001,
    ):
        """Create a body at rest at the origin, level, heading +x, motors off.

        Args:
            airframe: mass, inertia, drag and crash speed.
            layout: motor positions and spins.
            torque_per_thrust_m: yaw reaction torque per N of thrust, m.
            motor_time_constant_s: first-order motor lag, s (0: none).
            dt: step, s.
        """
        self.dt = dt
        self.mass = airframe.mass_kg
        self.jx, self.jy, self.jz = airframe.inertia_kg_m2
        self.drag = airframe.linear_drag_n_s_per_m
        self.crash_speed = airframe.crash_speed_m_s
        tau = motor_time_constant_s
        self.alpha = 1.0 if tau <= 0.0 else -math.expm1(-dt / tau)
        self.rx = tuple(x for x, _ in layout.positions_m)
        self.ry = tuple(y for _, y in layout.positions_m)
        self.yaw_k = tuple(s * torque_per_thrust_m for s in layout.spins)
        self.thrusts = [0.0, 0.0, 0.0, 0.0]
        self.kf = 0.0
        self.speed_lag = False
        self.omegas = [0.0, 0.0, 0.0, 0.0]
        self.ground_r = 0.0
        self.ground_h = 0.0
        self.rotor_drag: tuple[float, float, float] | None = None
        self.crashed = False
        self.impact_speed = 0.0
        self.set_state((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))

    def set_aero(
        self,
        thrust_coefficient_n_s2: float,
        speed_lag: bool = False,
        ground_effect: tuple[float, float] | None = None,
        rotor_drag_kg_per_rad: tuple[float, float, float] | None = None,
    ) -> None:
        """Turn on the rotor effects of the module docstring.

        Args:
            thrust_coefficient_n_s2: kf of F = kf w^2, N/(rad/s)^2.
            speed_lag: the motor lag acts on rotor speed (``rotor-lag``).
            ground_effect: (rotor radius, rotor height when landed), m;
                None: no ground effect.
            rotor_drag_kg_per_rad: (Kx, Ky, Kz), kg/rad; None: no rotor drag.
        """
        self.kf = thrust_coefficient_n_s2
        self.speed_lag = speed_lag
        self.omegas = [math.sqrt(max(f, 0.0) / self.kf) for f in self.thrusts]
        self.ground_r, self.ground_h = ground_effect or (0.0, 0.0)
        self.rotor_drag = rotor_drag_kg_per_rad

    def set_thrusts(self, thrusts_n: tuple[float, ...]) -> None:
        """Set the four motors' current (lagged) thrusts, N, and their rotor speeds."""
        self.thrusts[:] = [max(float(f), 0.0) for f in thrusts_n]
        if self.kf > 0.0:
            self.omegas = [math.sqrt(f / self.kf) for f in self.thrusts]

    def ground_effect_gain(self) -> float:
        """Cheeseman-Bennett thrust gain at the current height (1: none)."""
        r = self.ground_r
        if r <= 0.0:
            return 1.0
        z = self.pz + self.ground_h
        z = z if z > 0.5 * r else 0.5 * r
        k = r / (4.0 * z)
        return 1.0 / (1.0 - k * k)

    def set_state(
        self,
        position_world: tuple[float, float, float],
        velocity_world: tuple[float, float, float],
        q_world_body: tuple[float, float, float, float],
        omega_body: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        """Place the body (an emulator hook: tests, scenarios, resets).

        A position at or below z = 0 puts it on the ground, lying flat.

        Args:
            position_world: m.
            velocity_world: m/s.
            q_world_body: [w, x, y, z] (normalised here).
            omega_body: FLU, rad/s.
        """
        self.px, self.py, self.pz = (float(c) for c in position_world)
        self.vx, self.vy, self.vz = (float(c) for c in velocity_world)
        w, x, y, z = (float(c) for c in q_world_body)
        n = math.sqrt(w * w + x * x + y * y + z * z)
        if not n > 0.0:
            raise ValueError(f"q_world_body = {q_world_body!r}: expected non-zero")
        self.qw, self.qx, self.qy, self.qz = w / n, x / n, y / n, z / n
        self.wx, self.wy, self.wz = (float(c) for c in omega_body)
        self.ax = self.ay = self.az = 0.0
        self.on_ground = False
        if self.pz <= 0.0:
            self._settle()

    def step(
        self,
        f1: float,
        f2: float,
        f3: float,
        f4: float,
        ext_x: float = 0.0,
        ext_y: float = 0.0,
        ext_z: float = 0.0,
    ) -> None:
        """Advance one step ``dt``.

        Args:
            f1: commanded (steady-state) thrust of M1, N; likewise f2..f4.
            f2: M2, N.
            f3: M3, N.
            f4: M4, N.
            ext_x: external force, world x, N; likewise ext_y, ext_z.
            ext_y: world y, N.
            ext_z: world z, N.
        """
        dt = self.dt
        th = self.thrusts
        k = self.alpha
        if self.speed_lag:
            t1, t2, t3, t4 = self._lag_speeds(f1, f2, f3, f4)
        else:
            t1 = th[0] = th[0] + k * (f1 - th[0])
            t2 = th[1] = th[1] + k * (f2 - th[1])
            t3 = th[2] = th[2] + k * (f3 - th[2])
            t4 = th[3] = th[3] + k * (f4 - th[3])
        if self.ground_r > 0.0:
            g = self.ground_effect_gain()
            t1, t2, t3, t4 = t1 * g, t2 * g, t3 * g, t4 * g
        total = t1 + t2 + t3 + t4
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        # body z in the world: third column of R(q)
        bx = 2.0 * (x * z + w * y)
        by = 2.0 * (y * z - w * x)
        bz = 1.0 - 2.0 * (x * x + y * y)
        m = self.mass
        fz = total * bz + ext_z - m * GRAVITY_M_S2
        if self.on_ground and fz <= 0.0:
            return  # resting: ground reaction and friction balance everything
        self.on_ground = False
        c = self.drag
        vx, vy, vz = self.vx, self.vy, self.vz
        ax = (total * bx + ext_x - c * vx) / m
        ay = (total * by + ext_y - c * vy) / m
        az = (fz - c * vz) / m
        if self.rotor_drag is not None:
            dx, dy, dz = self._rotor_drag_world()
            ax += dx / m
            ay += dy / m
            az += dz / m
        h = 0.5 * dt * dt
        self.px += vx * dt + ax * h
        self.py += vy * dt + ay * h
        self.pz += vz * dt + az * h
        self.vx = vx + ax * dt
        self.vy = vy + ay * dt
        self.vz = vz + az * dt
        self.ax, self.ay, self.az = ax, ay, az
        self._rotate(t1, t2, t3, t4)
        if self.pz <= 0.0:
            self.impact_speed = -self.vz
            if self.impact_speed > self.crash_speed:
                self.crashed = True
            self._settle()

    def _lag_speeds(
        self, f1: float, f2: float, f3: float, f4: float
    ) -> tuple[float, float, float, float]:
        """Lag each rotor's speed toward sqrt(F_cmd / kf); the thrusts kf w^2."""
        k, kf, om, th = self.alpha, self.kf, self.omegas, self.thrusts
        sqrt = math.sqrt
        w1 = om[0] = om[0] + k * ((sqrt(f1 / kf) if f1 > 0.0 else 0.0) - om[0])
        w2 = om[1] = om[1] + k * ((sqrt(f2 / kf) if f2 > 0.0 else 0.0) - om[1])
        w3 = om[2] = om[2] + k * ((sqrt(f3 / kf) if f3 > 0.0 else 0.0) - om[2])
        w4 = om[3] = om[3] + k * ((sqrt(f4 / kf) if f4 > 0.0 else 0.0) - om[3])
        t1 = th[0] = kf * w1 * w1
        t2 = th[1] = kf * w2 * w2
        t3 = th[2] = kf * w3 * w3
        t4 = th[3] = kf * w4 * w4
        return t1, t2, t3, t4

    def _rotor_drag_world(self) -> tuple[float, float, float]:
        """FÖRSTER's rotor drag -K (sum w_i) v_body, turned into the world, N."""
        kx, ky, kz = self.rotor_drag
        if self.speed_lag:
            o = self.omegas
            spin = o[0] + o[1] + o[2] + o[3]
        else:
            kf, th, sqrt = self.kf, self.thrusts, math.sqrt
            spin = sqrt(th[0] / kf) + sqrt(th[1] / kf) + sqrt(th[2] / kf)
            spin += sqrt(th[3] / kf)
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        r00 = 1.0 - 2.0 * (y * y + z * z)
        r01 = 2.0 * (x * y - w * z)
        r02 = 2.0 * (x * z + w * y)
        r10 = 2.0 * (x * y + w * z)
        r11 = 1.0 - 2.0 * (x * x + z * z)
        r12 = 2.0 * (y * z - w * x)
        r20 = 2.0 * (x * z - w * y)
        r21 = 2.0 * (y * z + w * x)
        r22 = 1.0 - 2.0 * (x * x + y * y)
        vx, vy, vz = self.vx, self.vy, self.vz
        bx = -kx * spin * (r00 * vx + r10 * vy + r20 * vz)  # -K spin R^T v
        by = -ky * spin * (r01 * vx + r11 * vy + r21 * vz)
        bz = -kz * spin * (r02 * vx + r12 * vy + r22 * vz)
        return (r00 * bx + r01 * by + r02 * bz, r10 * bx + r11 * by + r12 * bz,
                r20 * bx + r21 * by + r22 * bz)  # fmt: skip

    def _rotate(self, t1: float, t2: float, t3: float, t4: float) -> None:
        """Euler's equations and the quaternion exponential over one step."""
        dt = self.dt
        rx, ry, yk = self.rx, self.ry, self.yaw_k
        tau_x = ry[0] * t1 + ry[1] * t2 + ry[2] * t3 + ry[3] * t4
        tau_y = -(rx[0] * t1 + rx[1] * t2 + rx[2] * t3 + rx[3] * t4)
        tau_z = yk[0] * t1 + yk[1] * t2 + yk[2] * t3 + yk[3] * t4
        jx, jy, jz = self.jx, self.jy, self.jz
        p, q, r = self.wx, self.wy, self.wz
        p1 = p + dt * (tau_x - (jz - jy) * q * r) / jx
        q1 = q + dt * (tau_y - (jx - jz) * r * p) / jy
        r1 = r + dt * (tau_z - (jy - jx) * p * q) / jz
        self.wx, self.wy, self.wz = p1, q1, r1
        ox = 0.5 * (p + p1)
        oy = 0.5 * (q + q1)
        oz = 0.5 * (r + r1)
        rate = math.sqrt(ox * ox + oy * oy + oz * oz)
        half = 0.5 * rate * dt
        if half < 1e-9:
            cw, s = 1.0, 0.5 * dt  # sin(half)/rate to first order
        else:
            cw, s = math.cos(half), math.sin(half) / rate
        ex, ey, ez = ox * s, oy * s, oz * s
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        nw = w * cw - x * ex - y * ey - z * ez
        nx = w * ex + x * cw + y * ez - z * ey
        ny = w * ey - x * ez + y * cw + z * ex
        nz = w * ez + x * ey - y * ex + z * cw
        n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.qw, self.qx, self.qy, self.qz = nw * n, nx * n, ny * n, nz * n

    def _settle(self) -> None:
        """Put the body on the ground: stopped, flat on its feet or back."""
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        heading = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
        c, s = math.cos(0.5 * heading), math.sin(0.5 * heading)
        if 1.0 - 2.0 * (x * x + y * y) >= 0.0:  # body z up: on its feet
            self.qw, self.qx, self.qy, self.qz = c, 0.0, 0.0, s
        else:  # on its back: heading, then roll by pi
            self.qw, self.qx, self.qy, self.qz = 0.0, c, s, 0.0
        self.pz = 0.0
        self.vx = self.vy = self.vz = 0.0
        self.ax = self.ay = self.az = 0.0
        self.wx = self.wy = self.wz = 0.0
        self.on_ground = True

    def specific_force_body_g(self) -> tuple[float, float, float]:
        """What an ideal accelerometer reads: R^T (a - g), body FLU, in g.

        (0, 0, 1) at rest on the feet or in hover, (0, 0, -1) on the back,
        (0, 0, 0) in free fall.
        """
        fx, fy, fz = self.ax, self.ay, self.az + GRAVITY_M_S2
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        g = 1.0 / GRAVITY_M_S2
        bx = (1.0 - 2.0 * (y * y + z * z)) * fx + 2.0 * (x * y + w * z) * fy
        bx += 2.0 * (x * z - w * y) * fz
        by = 2.0 * (x * y - w * z) * fx + (1.0 - 2.0 * (x * x + z * z)) * fy
        by += 2.0 * (y * z + w * x) * fz
        bz = 2.0 * (x * z + w * y) * fx + 2.0 * (y * z - w * x) * fy
        bz += (1.0 - 2.0 * (x * x + y * y)) * fz
        return bx * g, by * g, bz * g
