"""The vehicle's own hover with realism: MPC_THR_HOVER, HOLD and LAND.

`sitl.px4.thrust_command` inverts the command -> thrust path the vehicle
really has. Checked against the closed form (the hover command that gives
m g through the firmware's own forward path: the compensated line, or the
uncompensated map at the cell's voltage under the hover current), against
the emulated vehicle itself (it hovers level on that command), and at the
vehicle's faces: the PARAM_VALUE the server sends, the HOLD it holds and the
LAND's descent rate, on every profile, full and half charged.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from protocol.codec import Received
from protocol.frames import GRAVITY_M_S2
from protocol.messages import ParamRequestRead, ParamValue
from protocol.thrust import LEGACY_THRUST_FULL
from sitl.firmware.battery_compensation import CompensatedThrust, UncompensatedThrust
from sitl.firmware.commander import LegacySetpoint
from sitl.firmware.thrust_map import hover_command, thrust_function
from sitl.physics.battery import Battery
from sitl.physics.realism import Realism
from sitl.profile import load_profile
from sitl.px4 import autopilot
from sitl.px4.server import VehicleServer
from sitl.px4.state_machine import Mode
from sitl.px4.thrust_command import VehicleThrust
from sitl.vehicle import Vehicle

PROFILES = ["cf1-2014", "cf21"]
CHARGES = [1.0, 0.5, 0.2]
VARIANTS = {
    "realistic": Realism.realistic(),
    "battery": Realism(battery=True),
    "thrust": Realism(thrust=True),
}


def closed_form_hover(name: str, realism: Realism, soc: float) -> float:
    """The command u with 4 F(u) = m g through the vehicle's forward path.

    Compensated: the firmware's PWM on the 2.1+ cubic at a settled
    low-pass, the command found by bisection. Uncompensated: F_map(u)
    (V / V_ref)^2 with V the cell's terminal voltage at the hover current
    (`sitl.physics.battery.Battery` loaded with four hover thrusts).
    """
    p = load_profile(name)
    weight = p.airframe.mass_kg * GRAVITY_M_S2
    bat = replace(p.realism.battery, initial_soc=soc)
    v = bat.map_reference_v
    if realism.battery:
        cell = Battery(bat, weight / 4.0)
        v = cell.update([weight / 4.0] * 4, 1e-12)  # the load, no drain
    comp = p.realism.compensation
    if realism.thrust and comp is not None:
        forward = CompensatedThrust(comp, p.rates.main_hz)
        forward.v_filtered = v
        f = lambda u: forward.thrust_n(int(u), v)  # noqa: E731
    elif realism.battery:
        f = lambda u: UncompensatedThrust(  # noqa: E731
            thrust_function(p.thrust_map), bat.map_reference_v
        ).thrust_n(u, v)
    else:
        f = thrust_function(p.thrust_map)
    low, high = 0.0, float(p.thrust_map.command_max)
    for _ in range(60):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if 4.0 * f(mid) < weight else (low, mid)
    return 0.5 * (low + high)


@pytest.mark.parametrize("name", PROFILES)
@pytest.mark.parametrize("variant", list(VARIANTS))
@pytest.mark.parametrize("soc", CHARGES)
def test_hover_command_is_the_closed_form(name, variant, soc):
    realism = VARIANTS[variant]
    p = load_profile(name)
    got = VehicleThrust(p, realism, soc if realism.battery else None).hover_command()
    # the compensated PWM is an integer: 1 count of 65535 in the motor voltage
    assert got == pytest.approx(closed_form_hover(name, realism, soc), rel=2e-4)
    if realism.thrust and p.realism.compensation is not None:  # the line, exactly
        line = p.weight_n / 4.0 / p.realism.compensation.thrust_max_n * 65535
        assert got == pytest.approx(line, rel=1e-12)


def test_hover_command_ideal_is_the_maps():
    for name in PROFILES:
        p = load_profile(name)
        assert VehicleThrust(p, Realism()).hover_command() == hover_command(p)
        # thrust without battery on cf1-2014: FW-2014 has no compensation
    p = load_profile("cf1-2014")
    assert VehicleThrust(p, Realism(thrust=True)).hover_command() == hover_command(p)


def test_the_inverse_is_exact_off_hover():
    """command_for(F) gives F through the forward path, 0.3 ... 1.3 x hover."""
    for name in PROFILES:
        p = load_profile(name)
        for soc in CHARGES:
            model = VehicleThrust(p, Realism.realistic(), soc)
            bat = replace(p.realism.battery, initial_soc=soc)
            for scale in (0.3, 0.7, 1.0, 1.3):
                f = scale * p.weight_n / 4.0
                u = model.command_for(f)
                if u >= p.thrust_map.command_max:
                    continue  # more than the cell can give
                cell = Battery(bat, p.weight_n / 4.0)
                v = cell.update([f] * 4, 1e-12)
                if model.compensated:
                    back = u / 65535 * p.realism.compensation.thrust_max_n
                else:
                    fwd = UncompensatedThrust(thrust_function(p.thrust_map),
                                              bat.map_reference_v)  # fmt: skip
                    back = fwd.thrust_n(u, v)
                assert back == pytest.approx(f, rel=1e-9)


def hover_vehicle(name: str, realism: Realism, soc: float) -> Vehicle:
    """A vehicle at 1 m, its motors already at hover thrust."""
    p = load_profile(name)
    v = Vehicle(p, (0.0, 0.0, 1.0), seed=3, realism=realism, battery_soc=soc)
    v.set_state((0.0, 0.0, 1.0), motor_thrusts_n=[p.weight_n / 4.0] * 4)
    return v


def height_after(v: Vehicle, command, seconds: float) -> tuple[float, float]:
    """Fly ``command(v)`` on all motors (level setpoint); z (m), vz (m/s) after.

    The first second the vehicle is held at 1 m (a test stand): the cell
    sags under the load and the firmware's voltage low-pass (0.1 s, from
    4.2 V at boot) settles to it, as before a real take-off; then it is let
    go. The command is asked anew every 10 ms (the cell drains: 5 mV in 2 s
    on a full cf1-2014 cell).
    """
    v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, 0))  # releases a thrust lock
    for k in range(round((1.0 + seconds) / 0.01)):
        u = int(round(command(v)))
        v.set_setpoint(LegacySetpoint(0.0, 0.0, 0.0, u))
        v.step(10)
        if k < 100:
            v.set_state((0.0, 0.0, 1.0))
    return v.position_world[2], v.velocity_world[2]


@pytest.mark.parametrize("name", PROFILES)
@pytest.mark.parametrize("soc", [1.0, 0.5])
def test_the_realistic_vehicle_hovers_on_it(name, soc):
    """1.5 s on the derived command: level within 1 cm/s, 1 cm; the ideal map's not."""
    realism = Realism.realistic()
    p = load_profile(name)
    model = VehicleThrust(p, realism, soc)
    z, vz = height_after(
        hover_vehicle(name, realism, soc),
        lambda v: VehicleThrust.of(v).hover_command(),
        1.5,
    )
    assert abs(vz) < 0.01 and abs(z - 1.0) < 0.01
    ideal_u = hover_command(p)
    if abs(model.hover_command() / ideal_u - 1.0) > 0.01:  # the map is off here
        z, _ = height_after(hover_vehicle(name, realism, soc), lambda v: ideal_u, 1.5)
        assert abs(z - 1.0) > 0.1


def read_hover(server: VehicleServer) -> float:
    read = ParamRequestRead(target_system=1, target_component=1,
                            param_id="MPC_THR_HOVER")  # fmt: skip
    (out,) = server.handle(Received(read, 245, 191, 0, False, 2, b""), 0.0)
    assert isinstance(out.message, ParamValue)
    return out.message.param_value


@pytest.mark.parametrize("name", PROFILES)
def test_mpc_thr_hover_is_the_realistic_hover(name):
    p = load_profile(name)
    ideal = read_hover(VehicleServer(Vehicle(p)))
    assert ideal == pytest.approx(hover_command(p) / LEGACY_THRUST_FULL, rel=1e-12)
    for soc in CHARGES:
        v = Vehicle(p, realism=Realism.realistic(), battery_soc=soc)
        got = read_hover(VehicleServer(v))
        expected = closed_form_hover(name, Realism.realistic(), soc)
        assert got == pytest.approx(expected / LEGACY_THRUST_FULL, rel=2e-4)
    # live: the cell drains, the uncompensated hover rises
    v = Vehicle(p, realism=Realism(battery=True), battery_soc=0.5)
    server = VehicleServer(v)
    before = read_hover(server)
    v._battery.soc = 0.2
    assert read_hover(server) > before + 0.01
    listed = [o.message for o in server._param_list(None, 0.0)]
    names = [m.param_id for m in listed]
    assert names.count("MPC_THR_HOVER") == 1
    assert listed[names.index("MPC_THR_HOVER")].param_value == read_hover(server)


def flown_server(name: str, realism: Realism, soc: float, z: float) -> VehicleServer:
    """An armed vehicle at height z in HOLD, motors at hover thrust."""
    p = load_profile(name)
    v = Vehicle(p, (0.0, 0.0, z), seed=5, realism=realism, battery_soc=soc)
    v.set_state((0.0, 0.0, z), motor_thrusts_n=[p.weight_n / 4.0] * 4)
    server = VehicleServer(v)
    server.sm.request_arm(0.0, landed=False, blocked="", force=True)
    return server


def fly(server: VehicleServer, seconds: float, every=None) -> None:
    """Step the vehicle with the server's 100 Hz control tick."""
    v = server.vehicle
    end = v.t + seconds
    while v.t < end - 1e-9:
        server.control(v.t)
        v.step(10)
        if every is not None:
            every(v)


@pytest.mark.parametrize("name", PROFILES)
@pytest.mark.parametrize("soc", [1.0, 0.5])
def test_hold_is_level_on_the_realistic_vehicle(name, soc):
    """HOLD at 1 m: the PD has no integral, so any thrust error is a sag.

    Steady z error = thrust error / (m KP): within 2 mm after 5 s.
    """
    server = flown_server(name, Realism.realistic(), soc, 1.0)
    assert server.sm.mode is Mode.HOLD
    fly(server, 5.0)
    zs: list[float] = []
    fly(server, 1.0, lambda v: zs.append(v.position_world[2]))
    assert max(abs(z - 1.0) for z in zs) < 0.002


def drag_descent_rate(name: str) -> float:
    """LAND's steady descent with rotor drag: KD (v_ref - v) = Kz (sum w) v / m.

    The P term is zero (LAND's z target is where the vehicle is), so the
    commanded thrust is m (g + KD (v_ref - v)) and the drag -Kz (sum w) v,
    w = sqrt(F_hover / kf) per rotor, balances the rest.
    """
    p = load_profile(name)
    aero = p.realism.aero
    spin = 4.0 * math.sqrt(p.weight_n / 4.0 / aero.thrust_coefficient_n_s2)
    damping = aero.rotor_drag_kg_per_rad[2] * spin / p.airframe.mass_kg
    return autopilot.KD * autopilot.DESCENT_RATE / (autopilot.KD + damping)


@pytest.mark.parametrize("name", PROFILES)
@pytest.mark.parametrize("soc", [1.0, 0.5])
def test_land_descends_at_its_rate_on_the_realistic_vehicle(name, soc):
    """LAND from 1.5 m: between 0.8 and 0.4 m it descends as the closed form says.

    With every effect on the rate is the drag-balanced one; without drag it
    is DESCENT_RATE itself.
    """
    for realism, rate in ((Realism.realistic(), drag_descent_rate(name)),
                          (replace(Realism.realistic(), drag=False),
                           autopilot.DESCENT_RATE)):  # fmt: skip
        server = flown_server(name, realism, soc, 1.5)
        fly(server, 2.0)  # settle the hold
        server.sm.request_mode(server.vehicle.t, Mode.LAND)
        speeds: list[float] = []
        fly(server, 6.0, lambda v, out=speeds: out.append(-v.velocity_world[2])
            if 0.4 < v.position_world[2] < 0.8 else None)  # fmt: skip
        assert len(speeds) > 50
        assert max(abs(s - rate) for s in speeds) < 0.002, (rate, speeds)
        assert server.vehicle.landed and not server.vehicle.crashed
