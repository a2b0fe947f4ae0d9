"""The vehicle a flight flies: its model, the guidance built on it, the loop's delay.

A vehicle file (``--vehicle`` or ``--profile``) is known before anything is
sent; a ``px4`` vehicle's model is read from its parameters once connected
(`FlownVehicle.read_px4`). Either way the mission's ``[vehicle]`` is checked
against the model (`offboard.mission.vehicle_check`) before the guidance is
built on it: the thrust model, the vehicle's lags, drag and ground effect,
and tracking gains designed for the lab's loop delay, redesigned once the
delay is measured on the ground (`FlownVehicle.design_gains`).
"""

from __future__ import annotations

from offboard.flight.config import FlyConfig
from offboard.flight.link.vehicle_params import read_params
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.session import Session
from offboard.flight_plan import FeedForward
from offboard.guidance.gain_design import DELAY_S, loop_delay_s, vehicle_gains
from offboard.guidance.source_tuning import FixStatistics
from offboard.guidance.step import Guidance
from offboard.guidance.vehicle_compensation import lead_lags
from offboard.guidance.vehicle_thrust import thrust_model
from offboard.mission.model import MissionError, VehicleLimits
from offboard.mission.vehicle_check import check_flown_vehicle
from offboard.vehicle.model import VehicleModel
from offboard.vehicle.px4 import PX4, PX4_PARAMS, px4_vehicle


class FlownVehicle:
    """The vehicle flown and its guidance (the model None until known).

    Args:
        config: the flight's configuration (vehicle, thrust scale, yaw mode,
            feed-forward leads, parameter timeout).
        limits: the mission's ``[vehicle]``, checked against the model.
        source: the mission file's name, for the messages of a misfit.
    """

    def __init__(self, config: FlyConfig, limits: VehicleLimits, source: str):
        self.config = config
        self.limits = limits
        self.source = source
        self.name = config.vehicle or config.profile
        """A vehicle file's name or path, or ``px4``."""
        self.model: VehicleModel | None = None
        self.loop_delay_s = DELAY_S
        """The setpoint's way to the vehicle, s: the lab's until measured."""
        self._guidance: Guidance | None = None

    @property
    def guidance(self) -> Guidance:
        """Tracking, attitude and thrust for the model (once it is known)."""
        if self._guidance is None:
            raise RuntimeError("the vehicle model is not known yet (px4: connect)")
        return self._guidance

    @property
    def label(self) -> str:
        """The vehicle's name for the summary (``profile``): the model's, or px4."""
        return self.model.name if self.model else PX4

    @property
    def feed_forward(self) -> FeedForward:
        """The feed-forward's leads, s: configured, else the vehicle's lags.

        The direction is taken the loop's delay (the setpoint's way to the
        vehicle, measured on the ground: `loop_delay_s`) plus what the
        vehicle's attitude loop adds beyond its first-order lag ahead.
        """
        v, c = self.model, self.config
        lead = v.attitude_lag_s if v else 0.0
        lead_z = v.thrust_lag_s if v else 0.0
        return FeedForward(
            lead if c.ff_lead_s is None else c.ff_lead_s,
            lead_z if c.ff_lead_z_s is None else c.ff_lead_z_s,
            self.loop_delay_s + (v.attitude_delay_s if v else 0.0),
        )

    def use(self, vehicle: VehicleModel) -> None:
        """Fly ``vehicle``: the mission checked against it, its guidance built.

        Raises:
            MissionError: the mission's ``[vehicle]`` does not fit it (the
                mission file and both values named).
            ValueError: its thrust model cannot be used.
        """
        try:
            check_flown_vehicle(self.limits, vehicle)
        except MissionError as exc:
            raise exc.with_source(self.source) from None
        self.model = vehicle
        self._guidance = Guidance(
            self.limits, thrust_model(vehicle, self.config.thrust_scale),
            yaw_mode=self.config.yaw_mode, drag_per_s=vehicle.drag_per_s,
            tilt_correction_per_s=vehicle.tilt_correction_per_s,
            lag_s=lead_lags(vehicle), gains=vehicle_gains(vehicle),
            rotor_radius_m=vehicle.rotor_radius_m,
            rotor_height_m=vehicle.rotor_height_m,
            battery_reference_v=vehicle.battery_reference_v,
        )  # fmt: skip

    def read_px4(self, session: Session) -> str | None:
        """``--vehicle px4``: the model from the vehicle's parameters.

        Returns the progress line (None when the model was known already).

        Raises:
            FlightEnded: VEHICLE_PARAMS_FAILED (unanswered or unusable).
        """
        if self.model is not None:
            return None
        params = read_params(session, PX4_PARAMS, self.config.param_timeout_s)
        limits = self.limits
        try:
            self.use(px4_vehicle(params, limits.mass, limits.thrust_min,
                                 limits.thrust_max))  # fmt: skip
        except ValueError as exc:
            raise FlightEnded(Outcome.VEHICLE_PARAMS_FAILED, str(exc)) from None
        model = self.model
        assert model is not None
        lag = f"attitude lag {model.attitude_lag_s:.3f} s"
        return f"vehicle px4: {model.description}; {lag}"

    def design_gains(
        self, fixes: FixStatistics, rtt: float | None
    ) -> dict[str, object]:
        """The tracking gains for the loop's delay as measured on the ground.

        ``fixes``: the position stream's rate and latency; ``rtt``: the
        link's round trip, s (None: unmeasured). Returns the figures the
        recording's ``position_stream`` adds.
        """
        assert self.model is not None
        delay = loop_delay_s(fixes.latency_s, 1.0 / fixes.rate_hz, rtt)
        self.guidance.set_gains(vehicle_gains(self.model, delay))
        self.loop_delay_s = delay
        return {"round_trip_s": rtt, "loop_delay_s": round(delay, 4)}
