"""What ``offboard fly`` is asked to do: one frozen `FlyConfig`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from offboard.flight.position_source import PositionSource
from offboard.flight_plan.stretch import Margins
from offboard.guidance.attitude import YawMode
from offboard.replanning.replanner import ReplanSettings
from offboard.vehicle.model import VehicleModel


@dataclass(frozen=True)
class FlyConfig:
    """Everything ``offboard fly`` needs."""

    mission: str
    connect: str = "udpin:0.0.0.0:14540"
    profile: str = "cf1-2014"  # a Crazyflie's thrust map and vehicle file
    vehicle: str | None = None  # NAME | FILE | "px4" (offboard.vehicle); None: profile
    rate_hz: float = 100.0
    sysid: int | None = None
    tlog: Path | None = None
    signing_key: Path | None = None
    yaw_mode: YawMode = YawMode.HOLD
    hold_s: float = 3.0
    thrust_scale: float = 1.0
    ff_lead_s: float | None = None  # s (FlightPlan.reference); None: the vehicle's
    # attitude lag (offboard.vehicle.model: 0.25 s for cf1-2014, as always)
    ff_lead_z_s: float | None = None  # s; None: the vehicle's thrust lag
    thrust_margin: float = 0.1
    jerk_max: float = 7.0  # m/s^3: the plans' thrust-vector rate (with_margins)
    tilt_margin_deg: float = 5.0
    stretch: bool = False  # a fixed tf infeasible with the margins: fly the minimum
    # tf under them + 1 % (offboard.flight_plan.stretch), timed constraints scaled
    record: Path | None = None
    viewer: str | None = None
    connect_timeout_s: float = 10.0
    preflight_timeout_s: float = 5.0
    param_timeout_s: float = 3.0  # vehicle s for the parameters of --vehicle px4
    mode_timeout_s: float = 3.0
    prestream_s: float = 1.0
    telemetry_timeout_s: float = 0.5
    stale_limit_s: float = 0.5
    tracking_limit_m: float = 0.5
    start_tolerance_m: float = 0.3
    position: PositionSource = PositionSource.AUTO  # offboard.flight.position_source
    mocap: str | None = None  # udpin:HOST:PORT: mocap ODOMETRY there, CRTP only
    # (offboard.flight.link.mocap_input: fused, and forwarded to the vehicle as extpos)
    replan: ReplanSettings | None = None  # None: no in-flight replanning
    target_sysid: int | None = None  # FOLLOW_TARGET source (offboard.replanning.target)
    target_link: str = "udpin:0.0.0.0:14560"  # where FOLLOW_TARGET arrives
    target_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, world

    def margins(self, vehicle: VehicleModel | None) -> Margins:
        """The flight's thrust, tilt and jerk margins on ``vehicle``.

        The thrust margin keeps ``thrust_margin`` of the range back for the
        feedback, plus the vehicle's thrust uncertainty
        (`VehicleModel.thrust_uncertainty`: a vehicle that much weaker than
        its model still has that feedback margin at the top). None: the
        vehicle is not known yet (px4 before it is heard), no uncertainty.
        """
        thrust = self.thrust_margin
        if vehicle is not None:
            span = vehicle.thrust_max_n - vehicle.thrust_min_n
            thrust += vehicle.thrust_uncertainty * vehicle.thrust_max_n / span
        return Margins(thrust, math.radians(self.tilt_margin_deg), self.jerk_max)
