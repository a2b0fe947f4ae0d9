"""``offboard fly``: the session that flies a mission over MAVLink or CRTP.

The ``--connect`` URL picks the link (`offboard.flight.link.link_choice`):
MAVLink (``udpin:``/``udpout:``) or CRTP through cflib (``udp://``,
``radio://``); the phases below are the same, their vehicle actions the
link's (`offboard.flight.link.mavlink_phases`, `offboard.flight.link.crtp_phases`).
Phases, each with a deadline (vehicle seconds unless said otherwise):

1. connect: wait for the vehicle's heartbeat (``connect_timeout_s`` wall s);
   the first autopilot heard, or ``--sysid``; over CRTP cflib's connect,
   the parameters and the log blocks. With ``--vehicle px4`` the
   vehicle model is then read from the vehicle's parameters
   (`offboard.flight.link.vehicle_params`); any other vehicle is a file, read
   and checked against the mission's ``[vehicle]`` before anything is sent
   (`offboard.mission.vehicle_check`).
2. preflight: fresh telemetry, a position source chosen (``--position``,
   `offboard.flight.position_source`: motion capture or the vehicle's own
   estimate) and measured (rate, latency, noise: the estimator is tuned to
   it, `offboard.guidance.source_tuning`), the estimator converged on it,
   and the vehicle on the ground below the mission's start (then a take-off
   is planned) or hovering near the start; the whole flight is planned.
   A vehicle found armed and in the air (a runner restarted mid-flight) is
   taken over instead and landed (`offboard.flight.takeover`); it is never
   armed (MAVLink only).
3. pre-stream: idle setpoints (level, zero thrust) for ``prestream_s``;
   then OFFBOARD is requested (retried every 0.5 s) and the vehicle armed
   (over CRTP the zero setpoints release the thrust lock: no arming).
4. fly: take-off, mission, hold, landing and touchdown (`offboard.flight_plan`)
   at ``rate_hz`` setpoints per vehicle second (`offboard.flight.session`);
   then disarm (over CRTP: zero setpoints until the motors stop).

Faults in flight -- telemetry silent for ``telemetry_timeout_s`` (or the
CRTP link lost), no position fix for ``stale_limit_s``, the vehicle out of
OFFBOARD, the position error beyond ``tracking_limit_m`` -- end the flight
with a named `Outcome`: the runner stops sending setpoints and sends one
NAV_LAND, so the vehicle's own failsafe (its offboard-loss landing) takes
over (over CRTP: the Crazyflie's watchdog, level-out then cut); the
runner never resumes. Ctrl-C (``stop`` set) in flight plans a landing from
the current state (`offboard.flight.landing`) and flies it before exiting
(outcome INTERRUPTED). Input that must not be believed is refused and
counted (`offboard.flight.link.vehicle_state`, `offboard.flight.link.rejections`);
once the vehicle is heard, a listening link talks to its address only.
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Callable

import numpy as np

from offboard.flight.config import FlyConfig
from offboard.flight.flight_metadata import mission_source, mission_text, vehicle_info
from offboard.flight.flown_vehicle import FlownVehicle
from offboard.flight.landing import LandingWorker, interrupt_landing
from offboard.flight.lift_off import LiftOff
from offboard.flight.link.link_choice import (
    open_mocap_input,
    open_vehicle_link,
    phases_for,
)
from offboard.flight.link.rejections import Rejections
from offboard.flight.link.vehicle_link import OWN_COMPID, OWN_SYSID, VehicleLink
from offboard.flight.link.vehicle_state import VehicleState
from offboard.flight.member import SwarmMember
from offboard.flight.mission_planning import plan_mission, plan_take_off_and_landing
from offboard.flight.outcome import FlightEnded, Outcome
from offboard.flight.position_source import PositionFixes
from offboard.flight.session import Session
from offboard.flight.source_choice import choose_source
from offboard.flight.summary import FlightLog, FlightSummary
from offboard.flight.takeover import airborne, take_over
from offboard.flight_plan import (
    NO_FEED_FORWARD,
    FlightPlan,
    Reference,
    hold_at_start,
    with_jerk_limit,
)
from offboard.flight_plan.stretch import (
    FlownPlan,
    Margins,
)
from offboard.guidance.estimation import Estimate, VelocityObserver
from offboard.guidance.source_tuning import FixStatistics
from offboard.guidance.step import Guidance, Setpoint
from offboard.guidance.vehicle_compensation import (
    tilt_world_from_q_ned_frd,
)
from offboard.mission.file import load_mission
from offboard.mission.model import Mission, MissionError
from offboard.planning import Plan
from offboard.recording import FlightRecorder
from offboard.replanning.in_flight import FlightReplanning
from offboard.replanning.target import TargetSource
from offboard.vehicle.file import load_vehicle, resolve_vehicle
from offboard.vehicle.model import VehicleModel
from offboard.vehicle.px4 import PX4
from protocol.codec import Codec
from protocol.link import UdpLink

_OR_PX4 = f", or {PX4} (read from the vehicle)"
"""What else ``--vehicle`` takes, for the message of an unknown one."""
PROGRESS_S = 0.5
"""Flight-time interval of the progress lines, s."""
TOUCHDOWN_SLACK_S = 30.0
"""Vehicle s the flight may outlast its plan (a Ctrl-C landing adds time)."""


class Runner:
    """One flight of one mission against one vehicle.

    Args:
        config: what to fly, where and how.
        stop: set to land and end (Ctrl-C).
        progress: gets one line per event.
        member: the vehicle's part in a swarm flight (`offboard.swarm.runner`),
            or None for a flight of its own.

    Raises:
        MissionError, ValueError, OSError, ProtocolError: bad input (mission,
            vehicle, a mission not fitting the vehicle, key file, link URL,
            what CRTP cannot fly), before anything is sent.
    """

    def __init__(
        self,
        config: FlyConfig,
        stop: threading.Event | None = None,
        progress: Callable[[str], None] | None = None,
        member: SwarmMember | None = None,
    ):
        self.config = config
        self.member = member
        self.stop = stop or threading.Event()
        self.progress = progress or (lambda _text: None)
        self.mission: Mission = (
            member.mission if member else load_mission(config.mission)
        )
        self.flown = FlownVehicle(config, self.mission.vehicle,
                                  mission_source(config.mission))  # fmt: skip
        """The vehicle flown, its model (None until read from ``px4``), its guidance."""
        if member is None:  # the flight's margins fit (else bad input, now)
            try:
                self._with_margins()
            except MissionError as exc:
                raise exc.with_source(mission_source(self.config.mission)) from None
        if self.flown.name != PX4:
            self.flown.use(load_vehicle(resolve_vehicle(self.flown.name, _OR_PX4)))
        self.rejections = Rejections(self.progress)
        positions = PositionFixes(config.position, config.stale_limit_s)
        self.vehicle = open_vehicle_link(config, self.rejections, positions)
        self.log = FlightLog(self.mission.name, self.flown.label)
        self.log.link = self.vehicle.kind.value
        self.session = Session(config, self.vehicle, self.log, self.stop,
                               self.mission.gravity)  # fmt: skip
        self.phases = phases_for(self.vehicle, self.session, self.progress)
        self.mocap = open_mocap_input(config, self.vehicle)  # --mocap: extpos too
        if self.mocap is not None:
            self.session.receivers.append(self.mocap.receive)
        self.recorder: FlightRecorder | None = None
        if config.record is not None or config.viewer is not None:
            self.recorder = FlightRecorder(config.record, viewer_url=config.viewer)
        self.flight: FlightPlan | None = None
        self.replanning: FlightReplanning | None = None
        self.target: TargetSource | None = None
        self.target_link: UdpLink | None = (
            None  # its own socket: the vehicle's is pinned
        )
        if config.target_sysid is not None:
            self.target = TargetSource(config.target_sysid)
            self.target_link = UdpLink(config.target_link, Codec(OWN_SYSID, OWN_COMPID))
            self.session.receivers.append(self._receive_target)
        self._landing_worker = LandingWorker(self._limited())
        self._landing = False
        self._takeover = False
        self._flight_t0 = 0.0
        self._lift_off = LiftOff()
        self._next_progress = 0.0
        self._flown: Mission | None = None
        self._planned: FlownPlan | None = None  # plan_mission's, once planned
        self._source_info: dict[str, object] = {}
        self._feed_forward = NO_FEED_FORWARD  # the flight's, once it starts (_fly)

    @property
    def vehicle_model(self) -> VehicleModel | None:
        """The model of the vehicle flown (None until read from ``px4``)."""
        return self.flown.model

    @property
    def guidance(self) -> Guidance:
        """Tracking, attitude and thrust for the vehicle flown (once it is known)."""
        return self.flown.guidance

    @property
    def link(self) -> UdpLink:
        """The UDP link to a MAVLink vehicle.

        Raises:
            TypeError: over CRTP (cflib owns that socket).
        """
        if not isinstance(self.vehicle, VehicleLink):
            raise TypeError(f"{self.config.connect}: a CRTP link has no UdpLink")
        return self.vehicle.link

    @property
    def state(self) -> VehicleState:
        """What the vehicle's telemetry says."""
        return self.vehicle.state

    @property
    def observer(self) -> VelocityObserver:
        """The velocity observer of the position fixes."""
        return self.session.observer

    # ---- the session ------------------------------------------------------

    def run(self) -> FlightSummary:
        """Fly; return the summary. Never raises for a fault."""
        outcome = Outcome.COMPLETED
        try:
            self.plan_mission()  # before connecting: no vehicle waits for a refusal
            self.phases.connect()
            self._read_vehicle()
            self._preflight()
            self._start()
            self._fly()
            self._finish()
        except FlightEnded as end:
            outcome = end.outcome
            self.log.reason = end.reason
            self.phases.abandon()
        finally:
            if self.mocap is not None:
                self.mocap.close()
                self.progress(self.mocap.describe())
            self.vehicle.close()
            if self.target_link is not None:
                self.target_link.close()
        if outcome is Outcome.COMPLETED and self._takeover:
            outcome = Outcome.TAKEN_OVER
        replan = self.replanning.summary() if self.replanning is not None else None
        summary = self.log.summary(outcome, self._takeover, replan,
                                   self.vehicle.rejected())  # fmt: skip
        if self.recorder is not None:
            self.recorder.log_outcome(summary.to_json())
            self.recorder.close()
        self.progress(f"outcome: {outcome.value} {self.log.reason}")
        return summary

    def _read_vehicle(self) -> None:
        """``--vehicle px4``: the model from the vehicle's parameters."""
        line = self.flown.read_px4(self.session)
        if line is not None:
            self.progress(line)

    def _design_gains(self, fixes: FixStatistics) -> None:
        """The tracking gains for the loop's delay as measured on the ground."""
        rtt = self.vehicle.round_trip_s()
        self._source_info |= self.flown.design_gains(fixes, rtt)
        seen = "unmeasured" if rtt is None else f"{1e3 * rtt:.0f} ms"
        self.progress(f"loop delay {1e3 * self.flown.loop_delay_s:.0f} ms "
                      f"(round trip {seen})")  # fmt: skip

    def _preflight(self) -> None:
        mission_plan = self.plan_mission()
        started, limit = self.session.now(), self.config.preflight_timeout_s
        choice = choose_source(self.session, limit)
        self._source_info = choice.to_json()
        if self.vehicle_model is not None:  # the loop's delay is known now
            self._design_gains(choice.stats)
        self.log.position_source = choice.source.value
        self.progress(choice.describe())
        left = limit - (self.session.now() - started)
        self.session.tick_until(
            self.session.estimate_ready,
            max(left, 0.0),
            Outcome.PREFLIGHT_FAILED,
            f"no converged estimate on {choice.source.value} fixes",
        )
        if self.phases.takes_over and airborne(self.state):  # a restarted runner
            self._takeover = True
            return
        est = self.session.estimate(self.session.now())
        ground = self._ground_position(est.position_world)
        self.flight = self.plan_flight(mission_plan, ground)
        if self.member is not None:  # hover at the start until the swarm starts
            self.flight = hold_at_start(self.flight, self.mission.start_position)
        self.log.fuel_planned = mission_plan.fuel
        self.log.segments = [s.name for s in self.flight.segments]
        self._start_replanning(mission_plan)
        if self.recorder is not None:
            gains = self.guidance.tracker.gains if self.vehicle_model else None
            vehicle = vehicle_info(self.flown.name, self.vehicle_model, gains,
                                   self.flown.feed_forward)  # fmt: skip
            self.recorder.log_mission(self.mission, mission_text(self.config.mission), {
                "profile": self.config.profile,
                "vehicle": vehicle,
                "planner": mission_plan.summary(),
                "flight_segments": self.log.segments,
                "position_source": self.log.position_source,
                "position_stream": self._source_info,
                "link": self.log.link,
            })  # fmt: skip
        gc.collect()  # now, on the ground: a full collection later could stall the
        gc.freeze()  # setpoint stream past the vehicle's offboard-loss timeout
        self.progress(f"planned {', '.join(self.log.segments)}: "
                      f"{self.flight.duration:.2f} s")  # fmt: skip

    def plan_mission(self) -> Plan:
        """The mission's preflight plan with the flight's margins; no vehicle needed.

        Planned once (`run` plans before connecting; later calls return the
        same plan). A fixed-tf mission feasible as written but not with the
        margins ends MARGINS_INFEASIBLE with the minimum tf under them, or
        with ``--stretch`` (`FlyConfig.stretch`) is flown at that tf
        (`offboard.flight_plan.stretch`): ``self.mission`` becomes the
        mission at the tf flown, and one progress line says so. A swarm
        member flies its share of the joint plan instead.

        Raises:
            FlightEnded: PLAN_INFEASIBLE (infeasible as written: the
                diagnosis ``offboard plan`` gives), MARGINS_INFEASIBLE, or
                SOLVER_FAILED (solver trouble in the plan, the diagnosis or
                the minimum-tf search).
        """
        if self.member is not None:
            return self.member.mission_plan
        if self._planned is None:
            margins, stretch = self._margins(), self.config.stretch
            self._planned = plan_mission(self.mission, margins, stretch, self.progress)
            self._flown = self._planned.flown
            stretched_from = self._planned.stretched_from
            if stretched_from is not None:
                self.mission = self._planned.written
                self.progress(
                    f"--stretch: tf {stretched_from:g} s -> {self.mission.tf:g} s "
                    "(the minimum under the flight's margins + 1 %; waypoint "
                    "and corridor times scaled with it)"
                )
        return self._planned.plan

    def plan_flight(self, mission_plan: Plan, ground: np.ndarray | None) -> FlightPlan:
        """Take-off (from ``ground``), the mission, hold and landing.

        Raises:
            FlightEnded: PLAN_INFEASIBLE or SOLVER_FAILED (take-off or landing).
        """
        return plan_take_off_and_landing(self._limited(), mission_plan, ground,
                                         self.config.hold_s)  # fmt: skip

    def _margins(self) -> Margins:
        """The flight's thrust, tilt and jerk margins (`FlyConfig.margins`)."""
        return self.config.margins(self.vehicle_model)

    def _with_margins(self) -> Mission:
        """The mission as flown: the flight's thrust, tilt and jerk margins."""
        return self._margins().apply(self.mission)

    def _limited(self) -> Mission:
        """The mission with the flight's jerk limit: for take-off and landing."""
        return with_jerk_limit(self.mission, self.config.jerk_max)

    def _start_replanning(self, mission_plan: Plan) -> None:
        """Set up in-flight replanning (`offboard.replanning.in_flight`)."""
        c = self.config
        if c.replan is None or self._flown is None or self.flight is None:
            return
        self.replanning = FlightReplanning(
            self._limited(), self._flown, mission_plan, self.flight, c.replan,
            self.state.clock.now, self.target, np.asarray(c.target_offset),
            c.hold_s,
        )  # fmt: skip
        self.session.after_tick = self._replan

    def _replan(self, t: float, period: float) -> None:
        """After a tick's setpoint went out: replan if due, take the new flight."""
        assert self.replanning is not None and self.flight is not None
        if not self.session.in_flight or self._landing:
            return
        ft = t - self._flight_t0
        new = self.replanning.step(ft, t, self.session.estimate, self.flight, period)
        if new is None:
            return
        self.flight = new
        last = self.replanning.results[-1] if self.replanning.results else None
        if self.recorder is not None and last is not None and last.accepted:
            start_t = self._flight_t0 + self.replanning.mission_start_ft
            self.recorder.log_replan(t, last.plan, start_t + last.switch_t)
        if self.replanning.failed:
            self.progress(f"t={ft:6.2f} s replanning failed: holding")

    def _ground_position(self, position: np.ndarray) -> np.ndarray | None:
        """Where the take-off starts, or None when already hovering at the start."""
        start, tol = self.mission.start_position, self.config.start_tolerance_m
        if self.state.landed is not False:  # on the ground (or unknown: assume so)
            if np.linalg.norm(position[:2] - start[:2]) <= tol:
                return position.copy()
        elif np.linalg.norm(position - start) <= tol / 2:
            return None
        raise FlightEnded(
            Outcome.PREFLIGHT_FAILED,
            f"vehicle at {np.round(position, 3).tolist()} is neither on the ground "
            f"below the start {start.tolist()} nor hovering at it "
            f"(tolerance {tol} m)",
        )

    def _idle(self, t: float) -> Setpoint:
        return self.guidance.idle(self.session.yaw())

    def _start(self) -> None:
        """Take over a vehicle found flying, or start it (the link's phase)."""
        if self._takeover:
            self.flight, self.log.armed_t = take_over(
                self.session, self.guidance, self._landing_worker, self.progress
            )
            self._landing = True
            self.log.segments = [s.name for s in self.flight.segments]
            return  # never arms
        self.phases.start(self._idle)
        self.log.armed_t = self.session.now()

    def _fly(self) -> None:
        assert self.flight is not None
        first = self.flight.segments[0]
        if first.name == "takeoff" and first.plan is not None:
            self._lift_off.begin(self.session.now())
            self.guidance.ground_z_world = float(first.plan.position[0, 2])
            if self.state.q_ned_frd is not None:  # its bias, on level ground
                tilt = tilt_world_from_q_ned_frd(self.state.q_ned_frd)
                self.guidance.lean.set_ground_tilt(tilt)
        self._feed_forward = self.flown.feed_forward
        self.session.in_flight = True
        self._flight_t0 = self.session.now()
        if self.replanning is not None:
            self.replanning.flight_t0 = self._flight_t0
        if self.recorder is not None:
            self.recorder.log_flight_plan(self.flight, self._flight_t0)
        limit = self.flight.duration + TOUCHDOWN_SLACK_S
        self.session.tick_until(
            self._touched_down, limit, Outcome.TRACKING_DIVERGED,
            "did not touch down", self._flight_setpoint,
        )  # fmt: skip
        self.session.in_flight = False

    def _touched_down(self, t: float) -> bool:
        assert self.flight is not None
        done = t - self._flight_t0 >= self.flight.segments[-1].start_t
        return done and bool(self.state.landed)

    def _finish(self) -> None:
        """Disarm (the link's phase), then the outcome of a Ctrl-C or a replan."""
        self.phases.finish(self._idle)
        self.log.disarmed_t = self.session.now()
        if self.stop.is_set():
            raise FlightEnded(Outcome.INTERRUPTED, "landed and disarmed after Ctrl-C")
        if self.replanning is not None and self.replanning.failed:
            why = "replanning failed: held, landed and disarmed"
            raise FlightEnded(Outcome.REPLAN_FAILED, why)

    # ---- one flight tick ----------------------------------------------------

    def _flight_setpoint(self, t: float) -> Setpoint:
        assert self.flight is not None
        if self.stop.is_set() and not self._landing:
            self._land_now(t)  # flies on until the landing is planned
        self._wait_for_lift_off(t)
        ft = t - self._flight_t0
        if self.member is not None:
            self._pass_gate(t, ft)
        ref = self.flight.reference(ft, self._feed_forward)
        est = self.session.estimate(t)
        yaw = self.session.yaw()
        battery_v = self._lift_off.battery_v(self.state)
        sp = self.guidance.step(t, ref, est, yaw, battery_v)
        if ref.segment == "touchdown" and self.state.landed:
            sp = self.guidance.idle(yaw)
        self._account(ft, ref, est, sp)
        return sp

    def _wait_for_lift_off(self, t: float) -> None:
        """Hold the flight clock until lift-off (`offboard.flight.lift_off`)."""
        if self._lift_off.lifted:
            return
        self._flight_t0 = t  # the plan waits at its start; it starts at lift-off
        ground = self.guidance.ground_z_world or 0.0
        height = self.session.estimate(t).position_world[2] - ground
        waited = self._lift_off.step(t, height, self.guidance)
        if waited is None:
            return
        if self.replanning is not None:
            self.replanning.flight_t0 = t
        self.progress(f"lift-off after {waited:.2f} s")
        if self.recorder is not None:
            assert self.flight is not None
            self.recorder.log_flight_plan(self.flight, self._flight_t0)

    def _pass_gate(self, t: float, ft: float) -> None:
        """Swarm flights: end the wait at the start when the whole swarm is there."""
        assert self.member is not None and self.flight is not None
        pos = self.session.estimate(t).position_world
        released = self.member.gate.step(self.member.name, self.flight, ft, pos,
                                         self.state.clock.rate)  # fmt: skip
        if released is not None:
            self.flight = released
            start = released.segment("mission").start_t  # type: ignore[union-attr]
            self.progress(f"swarm start at flight time {start:.2f} s")
            if self.recorder is not None:
                self.recorder.log_flight_plan(self.flight, self._flight_t0)

    def _land_now(self, t: float) -> None:
        """Ctrl-C in flight: plan a landing, then fly it (`interrupt_landing`)."""
        assert self.flight is not None
        if not self._landing_worker.started:
            self.progress("interrupted: landing")
        ft, rate = t - self._flight_t0, self.state.clock.rate
        landing = interrupt_landing(self._landing_worker, self.flight, ft, rate)
        if landing is None:
            return
        self.flight, self._landing = landing, True
        if self.recorder is not None:
            self.recorder.log_flight_plan(self.flight, self._flight_t0)

    def _account(self, ft: float, ref: Reference, est: Estimate, sp: Setpoint) -> None:
        error = float(np.linalg.norm(ref.position - est.position_world))
        t = self._flight_t0 + ft
        self._record(t, ref, est, sp, error)
        if self.member is not None and self.member.on_tick is not None:
            self.member.on_tick(self.member.name, t, ref.segment, est.position_world)
        if ft >= self._next_progress:
            self._next_progress = ft + PROGRESS_S
            e = np.round(ref.position - est.position_world, 3).tolist()
            self.progress(f"t={ft:6.2f} s {ref.segment:9s} error {error:.3f} m {e}")
        final = float(np.linalg.norm(est.position_world - self.mission.final_position))
        u_norm = float(np.linalg.norm(sp.u_world))
        self.log.add_tick(ft, ref.segment, error, u_norm, final)
        if self.session.in_flight and error > self.config.tracking_limit_m:
            why = f"position error {error:.3f} m at t = {ft:.2f} s"
            raise FlightEnded(Outcome.TRACKING_DIVERGED, why)

    def _record(
        self, t: float, ref: Reference, est: Estimate, sp: Setpoint, error: float
    ) -> None:
        if self.recorder is None:
            return
        v = self.state
        self.recorder.log_tick(
            t, ref_position=ref.position, ref_velocity=ref.velocity,
            est_position=est.position_world, est_velocity=est.velocity_world,
            setpoint_u_world=sp.u_world, thrust_normalized=sp.thrust,
            q_ned_frd_cmd=sp.q_ned_frd, vehicle_position=v.position_world,
            vehicle_velocity=v.velocity_world, q_ned_frd_vehicle=v.q_ned_frd,
            error_m=error,
        )  # fmt: skip

    def _receive_target(self) -> None:
        """FOLLOW_TARGET from the target's own socket, on the vehicle clock."""
        assert self.target is not None and self.target_link is not None
        if self.state.clock.synced:
            for rx in self.target_link.recv(0.0):
                self.target.accept(rx, self.state.clock.now())
