"""``offboard fly``: the session that flies a mission over MAVLink.

Phases, each with a deadline (vehicle seconds unless said otherwise):

1. connect: wait for the vehicle's heartbeat (``connect_timeout_s`` wall s);
   the first autopilot heard, or ``--sysid``.
2. preflight: fresh telemetry, the estimator converged on motion capture,
   and the vehicle on the ground below the mission's start (then a take-off
   is planned) or hovering near the start; the whole flight is planned.
   A vehicle found armed and in the air (a runner restarted mid-flight) is
   taken over instead and landed (`offboard.takeover`); it is never armed.
3. pre-stream: idle setpoints (level, zero thrust) for ``prestream_s``;
   then OFFBOARD is requested (retried every 0.5 s) and the vehicle armed.
4. fly: take-off, mission, hold, landing and touchdown (`offboard.flight_plan`)
   at ``rate_hz`` setpoints per vehicle second; then disarm.

Faults in flight -- telemetry silent for ``telemetry_timeout_s``, no
motion-capture fix for ``stale_limit_s``, the vehicle out of OFFBOARD, the
position error beyond ``tracking_limit_m`` -- end the flight with a named
`Outcome`: the runner stops sending setpoints and sends one NAV_LAND, so
the vehicle's own failsafe (its offboard-loss landing) takes over; the
runner never resumes. Ctrl-C (``stop`` set) in flight plans a landing from
the current state and flies it before exiting (outcome INTERRUPTED).
Input that must not be believed is refused and counted
(`offboard.vehicle_state`, `offboard.rejections`); once the vehicle is
heard, a listening link talks to its address only.
"""

from __future__ import annotations

import gc
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from offboard.attitude import YawMode
from offboard.estimation import ObserverParams, VelocityObserver, vehicle_accel_world
from offboard.flight_log import FlightLog
from offboard.flight_plan import (
    FlightPlan,
    build_flight,
    landing_from,
    with_jerk_limit,
    with_margins,
)
from offboard.guidance import Guidance, Setpoint
from offboard.mission import Mission
from offboard.mission_file import load_mission, resolve_mission
from offboard.outcome import Outcome
from offboard.planning import InfeasibleMission, plan
from offboard.recording import FlightRecorder
from offboard.rejections import Rejections
from offboard.replanning.in_flight import FlightReplanning
from offboard.replanning.replanner import ReplanSettings
from offboard.start_gate import hold_at_start
from offboard.swarm_member import SwarmMember
from offboard.takeover import airborne, take_over
from offboard.target import TargetSource
from offboard.thrust_map import load_thrust_map
from offboard.vehicle_state import VehicleState
from protocol.codec import Codec
from protocol.link import UdpLink
from protocol.messages import CommandLong, Heartbeat, SetAttitudeTarget
from protocol.signing import SigningConfig, load_signing_key
from protocol.tlog import TlogWriter

CMD_NAV_LAND, CMD_DO_SET_MODE, CMD_ARM_DISARM = 21, 176, 400
PX4_OFFBOARD = 6
OWN_SYSID, OWN_COMPID = 245, 191  # MAV_COMP_ID_ONBOARD_COMPUTER
RETRY_S = 0.5
PROGRESS_S = 0.5
"""Flight-time interval of the progress lines, s."""


@dataclass(frozen=True)
class FlyConfig:
    """Everything ``offboard fly`` needs."""

    mission: str
    connect: str = "udpin:0.0.0.0:14540"
    profile: str = "cf1-2014"
    rate_hz: float = 100.0
    sysid: int | None = None
    tlog: Path | None = None
    signing_key: Path | None = None
    yaw_mode: YawMode = YawMode.HOLD
    hold_s: float = 3.0
    thrust_scale: float = 1.0
    ff_lead_s: float = 0.25  # s: ~ the attitude loop's lag (FlightPlan.reference)
    ff_lead_z_s: float = 0.05
    thrust_margin: float = 0.1
    jerk_max: float = 7.0  # m/s^3: the plans' thrust-vector rate (with_margins)
    tilt_margin_deg: float = 5.0
    record: Path | None = None
    viewer: str | None = None
    connect_timeout_s: float = 10.0
    preflight_timeout_s: float = 5.0
    mode_timeout_s: float = 3.0
    prestream_s: float = 1.0
    telemetry_timeout_s: float = 0.5
    stale_limit_s: float = 0.5
    tracking_limit_m: float = 0.5
    start_tolerance_m: float = 0.3
    replan: ReplanSettings | None = None  # None: no in-flight replanning
    target_sysid: int | None = None  # FOLLOW_TARGET source (offboard.target)
    target_link: str = "udpin:0.0.0.0:14560"  # where FOLLOW_TARGET arrives
    target_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, world


class FlightEnded(Exception):
    """Raised inside the session to end the flight with an outcome."""

    def __init__(self, outcome: Outcome, reason: str):
        super().__init__(reason)
        self.outcome = outcome
        self.reason = reason


class Runner:
    """One flight of one mission against one vehicle."""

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
        self.thrust_map = load_thrust_map(config.profile).scaled(config.thrust_scale)
        signing = None
        if config.signing_key is not None:
            signing = SigningConfig(key=load_signing_key(config.signing_key))
        self._tlog = TlogWriter(config.tlog) if config.tlog else None
        self.link = UdpLink(config.connect, Codec(OWN_SYSID, OWN_COMPID, signing),
                            self._tlog)  # fmt: skip
        self.rejections = Rejections(self.progress)
        self._takeover = False
        self.state = VehicleState(config.sysid, self.rejections)
        self.observer = VelocityObserver(ObserverParams())
        self.log = FlightLog(self.mission.name, config.profile)
        self.guidance = Guidance(self.mission.vehicle, self.thrust_map,
                                 yaw_mode=config.yaw_mode)  # fmt: skip
        self.recorder: FlightRecorder | None = None
        if config.record is not None or config.viewer is not None:
            self.recorder = FlightRecorder(config.record, viewer_url=config.viewer)
        self.flight: FlightPlan | None = None
        self._flight_t0 = 0.0
        self._next_heartbeat = 0.0
        self._last_u = np.zeros(3)
        self._in_flight = False
        self._landing = False
        self._landing_job: tuple[threading.Thread, dict[str, object]] | None = None
        self._next_progress = 0.0
        self._fuel_tick: tuple[float, float] | None = None
        self._flown: Mission | None = None
        self.replanning: FlightReplanning | None = None
        self.target = (
            None if config.target_sysid is None else TargetSource(config.target_sysid)
        )
        self.target_link = None  # its own socket: the vehicle link is pinned
        if self.target is not None:
            self.target_link = UdpLink(config.target_link,
                                       Codec(OWN_SYSID, OWN_COMPID))  # fmt: skip

    # ---- the session ------------------------------------------------------

    def run(self) -> dict[str, object]:
        """Fly; return the summary (``outcome`` first). Never raises for a fault."""
        outcome = Outcome.COMPLETED
        try:
            self._connect()
            self._preflight()
            self._enter_offboard_and_arm()
            self._fly()
            self._disarm()
        except FlightEnded as end:
            outcome = end.outcome
            self.log.reason = end.reason
            self._abandon()
        finally:
            self.link.close()
            if self.target_link is not None:
                self.target_link.close()
            if self._tlog is not None:
                self._tlog.close()
        if outcome is Outcome.COMPLETED and self._takeover:
            outcome = Outcome.TAKEN_OVER
        summary = self.log.summary(outcome)
        summary["takeover"] = self._takeover
        if self.replanning is not None:
            summary["replan"] = self.replanning.summary()
        summary["rejected"] = self._rejected()
        if self.recorder is not None:
            self.recorder.log_outcome(summary)
            self.recorder.close()
        self.progress(f"outcome: {outcome.value} {self.log.reason}")
        return summary

    def _connect(self) -> None:
        end = time.monotonic() + self.config.connect_timeout_s
        next_beat = 0.0
        while not (self.state.system_id is not None and self.state.clock.synced):
            if time.monotonic() >= next_beat:  # a udpout link must speak first
                next_beat = time.monotonic() + 1.0
                self._send_heartbeat()
            if time.monotonic() > end:
                limit = self.config.connect_timeout_s
                raise FlightEnded(
                    Outcome.NO_VEHICLE, f"no heartbeat within {limit:g} s"
                )
            if self.stop.is_set():
                raise FlightEnded(Outcome.INTERRUPTED, "interrupted while connecting")
            self._receive(0.05)
        self._pin_vehicle()
        self.progress(f"connected to system {self.state.system_id}")

    def _pin_vehicle(self) -> None:
        """Listen to the vehicle's address only (nobody else can redirect us)."""
        sysid = self.state.system_id
        address = self.link.peer_address(sysid, 1) if sysid is not None else None
        if self.link.url.mode == "udpin" and address is not None:
            self.link.pin_peer(address)

    def _rejected(self) -> dict[str, dict[str, int]]:
        """Refused input: the codec's (undecodable) and the state's (unbelievable)."""
        return {
            "decode": dict(sorted(self.link.codec.rejected.items())),
            "input": self.rejections.as_dict(),
        }

    def _preflight(self) -> None:
        mission_plan = self._plan_mission()
        self._tick_until(
            lambda t: self._estimate_ready(t),
            self.config.preflight_timeout_s,
            Outcome.PREFLIGHT_FAILED,
            "no converged motion-capture estimate",
        )
        if airborne(self.state):  # a restarted runner: land what is flying
            self._takeover = True
            return
        est = self.observer.estimate(self._now())
        ground = self._ground_position(est.position_world)
        try:
            self.flight = build_flight(self._limited(), mission_plan, ground,
                                       self.config.hold_s)  # fmt: skip
        except InfeasibleMission as exc:
            raise FlightEnded(Outcome.PLAN_INFEASIBLE, str(exc)) from None
        if self.member is not None:  # hover at the start until the swarm starts
            self.flight = hold_at_start(self.flight, self.mission.start_position)
        self.log.fuel_planned = mission_plan.fuel
        self.log.segments = [s.name for s in self.flight.segments]
        self._start_replanning(mission_plan)
        if self.recorder is not None:
            self.recorder.log_mission(self.mission, self._mission_text(), {
                "profile": self.config.profile,
                "planner": mission_plan.summary(),
                "flight_segments": self.log.segments,
            })  # fmt: skip
        gc.collect()  # now, on the ground: a full collection later could stall the
        gc.freeze()  # setpoint stream past the vehicle's offboard-loss timeout
        self.progress(f"planned {', '.join(self.log.segments)}: "
                      f"{self.flight.duration:.2f} s")  # fmt: skip

    def _plan_mission(self):
        if self.member is not None:
            return self.member.mission_plan
        c = self.config
        flown = with_margins(
            self.mission, c.thrust_margin, math.radians(c.tilt_margin_deg), c.jerk_max
        )
        self._flown = flown
        try:
            return plan(flown)
        except InfeasibleMission as exc:
            raise FlightEnded(Outcome.PLAN_INFEASIBLE, str(exc)) from None

    def _limited(self) -> Mission:
        """The mission with the flight's jerk limit: for take-off and landing."""
        return with_jerk_limit(self.mission, self.config.jerk_max)

    def _start_replanning(self, mission_plan) -> None:
        """Set up in-flight replanning (`offboard.replanning.in_flight`)."""
        c = self.config
        if c.replan is None or self._flown is None or self.flight is None:
            return
        self.replanning = FlightReplanning(
            self._limited(), self._flown, mission_plan, self.flight, c.replan,
            self.state.clock.now, self.target, np.asarray(c.target_offset),
            c.hold_s,
        )  # fmt: skip

    def _replan(self, t: float, period: float) -> None:
        """After a tick's setpoint went out: replan if due, take the new flight."""
        assert self.replanning is not None and self.flight is not None
        if not self._in_flight or self._landing:
            return
        ft = t - self._flight_t0
        new = self.replanning.step(ft, t, self.observer.estimate, self.flight, period)
        if new is None:
            return
        self.flight = new
        last = self.replanning.results[-1] if self.replanning.results else None
        if self.recorder is not None and last is not None and last.accepted:
            start_t = self._flight_t0 + self.replanning.mission_start_ft
            self.recorder.log_replan(t, last.plan, start_t + last.switch_t)
        if self.replanning.failed:
            self.progress(f"t={ft:6.2f} s replanning failed: holding")

    def _estimate_ready(self, t: float) -> bool:
        est = self.observer.estimate(t) if self.observer.initialized else None
        return est is not None and est.converged and not est.stale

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

    def _enter_offboard_and_arm(self) -> None:
        if self._takeover:
            return take_over(self)  # never arms
        idle = lambda t: self.guidance.idle(self._yaw())  # noqa: E731
        self._tick_until(lambda t: False, self.config.prestream_s, None, "", idle)
        self._command_until(
            CMD_DO_SET_MODE, (1.0, float(PX4_OFFBOARD)),
            lambda: self.state.mode == "OFFBOARD", Outcome.OFFBOARD_REJECTED, idle,
        )  # fmt: skip
        self._command_until(
            CMD_ARM_DISARM, (1.0,), lambda: self.state.armed, Outcome.ARM_REJECTED, idle
        )
        self.log.armed_t = self._now()
        self.progress("armed in OFFBOARD")

    def _fly(self) -> None:
        assert self.flight is not None
        self._in_flight = True
        self._flight_t0 = self._now()
        if self.replanning is not None:
            self.replanning.flight_t0 = self._flight_t0
        if self.recorder is not None:
            self.recorder.log_flight_plan(self.flight, self._flight_t0)
        limit = self.flight.duration + 30.0  # a Ctrl-C landing may add time
        self._tick_until(self._touched_down, limit, Outcome.TRACKING_DIVERGED,
                         "did not touch down", self._flight_setpoint)  # fmt: skip
        self._in_flight = False

    def _touched_down(self, t: float) -> bool:
        assert self.flight is not None
        done = t - self._flight_t0 >= self.flight.segments[-1].start_t
        return done and bool(self.state.landed)

    def _disarm(self) -> None:
        idle = lambda t: self.guidance.idle(self._yaw())  # noqa: E731
        self._command_until(CMD_ARM_DISARM, (0.0,), lambda: not self.state.armed,
                            Outcome.DISARM_FAILED, idle)  # fmt: skip
        self.log.disarmed_t = self._now()
        if self.stop.is_set():
            raise FlightEnded(Outcome.INTERRUPTED, "landed and disarmed after Ctrl-C")
        if self.replanning is not None and self.replanning.failed:
            why = "replanning failed: held, landed and disarmed"
            raise FlightEnded(Outcome.REPLAN_FAILED, why)

    def _abandon(self) -> None:
        """After a fault: no more setpoints; one NAV_LAND so the vehicle lands."""
        if self.state.armed and self.state.system_id is not None:
            self._send_command(CMD_NAV_LAND, ())

    # ---- ticking ------------------------------------------------------------

    def _tick_until(
        self,
        done: Callable[[float], bool],
        timeout_s: float,
        outcome: Outcome | None,
        reason: str,
        setpoint: Callable[[float], Setpoint] | None = None,
    ) -> None:
        """Run setpoint ticks until ``done(t)``; after ``timeout_s`` end the flight.

        With ``outcome`` None the timeout is simply the end of the phase.
        """
        clock = self.state.clock
        period = 1.0 / self.config.rate_hz
        self._receive(0.0)  # what queued while the last phase planned: a fresh clock
        start = clock.now()
        t = math.ceil(start / period) * period
        while True:
            self._receive(min(clock.wall_until(t), 0.02))
            now = clock.now()
            if now < t:
                continue
            scheduled, t = t, t + period * max(1, math.floor((now - t) / period) + 1)
            wall0 = time.perf_counter()
            self._ingest_fixes()
            t_now = self._now(now)
            self._check_faults(t_now)
            if done(t_now):
                return
            if t_now - start > timeout_s:
                if outcome is None:
                    return
                raise FlightEnded(outcome, f"{reason} within {timeout_s:g} s")
            if setpoint is not None:
                self._send_setpoint(t_now, setpoint(t_now))
            if self.observer.initialized:  # the input from now on: this command
                self.observer.predict(t_now, self._accel())
            if setpoint is not None:
                cost = time.perf_counter() - wall0
                self.log.loop.add(scheduled, t_now, cost, period)
            self._heartbeat(t_now)
            if setpoint is not None and self.replanning is not None:
                self._replan(t_now, period)

    def _flight_setpoint(self, t: float) -> Setpoint:
        assert self.flight is not None
        if self.stop.is_set() and not self._landing:
            self._land_now(t)  # flies on until the landing is planned
        ft = t - self._flight_t0
        if self.member is not None:
            self._pass_gate(t, ft)
        ref = self.flight.reference(ft, self.config.ff_lead_s, self.config.ff_lead_z_s)
        est = self.observer.estimate(t)
        sp = self.guidance.step(t, ref, est, self._yaw())
        if ref.segment == "touchdown" and self.state.landed:
            sp = self.guidance.idle(self._yaw())
        self._account(ft, ref, est, sp)
        return sp

    def _pass_gate(self, t: float, ft: float) -> None:
        """Swarm flights: end the wait at the start when the whole swarm is there."""
        assert self.member is not None and self.flight is not None
        pos = self.observer.estimate(t).position_world
        released = self.member.gate.step(self.member.name, self.flight, ft, pos,
                                         self.state.clock.rate)  # fmt: skip
        if released is not None:
            self.flight = released
            start = released.segment("mission").start_t  # type: ignore[union-attr]
            self.progress(f"swarm start at flight time {start:.2f} s")
            if self.recorder is not None:
                self.recorder.log_flight_plan(self.flight, self._flight_t0)

    def _record(self, t: float, ref, est, sp: Setpoint, error: float) -> None:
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

    def _mission_text(self) -> str:
        try:
            return resolve_mission(self.config.mission).read_text()
        except (OSError, ValueError):
            return ""

    def _land_now(self, t: float) -> None:
        """Ctrl-C in flight: plan a landing from the state now, then fly it.

        The landing is planned in a worker thread (20-80 ms of wall time,
        several times that in vehicle time on an accelerated SITL: longer
        than the vehicle's offboard-loss timeout if the ticks waited) while
        the current plan is flown on; it starts at the flight time it was
        planned for. A landing that cannot be planned ends the flight, and
        the vehicle's own failsafe lands it.
        """
        if self._landing_job is None:
            est, ft = self.observer.estimate(t), t - self._flight_t0
            self.progress("interrupted: landing")
            out: dict[str, object] = {}
            args = (est.position_world, est.velocity_world, ft, out)
            worker = threading.Thread(target=self._plan_landing, args=args, daemon=True)
            worker.start()
            self._landing_job = (worker, out)
            return
        worker, out = self._landing_job
        if worker.is_alive():
            return
        if "error" in out:
            raise FlightEnded(Outcome.PLAN_INFEASIBLE, f"landing: {out['error']}")
        self.flight = out["flight"]  # type: ignore[assignment]
        self._landing = True
        if self.recorder is not None:
            self.recorder.log_flight_plan(self.flight, self._flight_t0)

    def _plan_landing(self, position, velocity, ft: float, out: dict) -> None:
        """Worker: the landing from (position, velocity) at flight time ``ft``."""
        try:
            out["flight"] = landing_from(self._limited(), position, velocity, 0.0, ft)
        except InfeasibleMission as exc:
            out["error"] = str(exc)

    def _account(self, ft: float, ref, est, sp: Setpoint) -> None:
        error = float(np.linalg.norm(ref.position - est.position_world))
        self._record(self._flight_t0 + ft, ref, est, sp, error)
        if self.member is not None and self.member.on_tick is not None:
            self.member.on_tick(self.member.name, self._flight_t0 + ft, ref.segment,
                                est.position_world)  # fmt: skip
        if ft >= self._next_progress:
            self._next_progress = ft + PROGRESS_S
            e = np.round(ref.position - est.position_world, 3).tolist()
            self.progress(f"t={ft:6.2f} s {ref.segment:9s} error {error:.3f} m {e}")
        self.log.flight_error.add(error)
        if ref.segment == "mission":
            self.log.mission_error.add(error)
        self._add_fuel(ft, ref.segment == "mission", float(np.linalg.norm(sp.u_world)))
        if ref.segment == "hold" and math.isnan(self.log.arrival_error_m):
            self.log.arrival_error_m = error  # at the mission's end
        if ref.segment == "hold":
            self.log.final_error_m = float(
                np.linalg.norm(est.position_world - self.mission.final_position)
            )
        if self._in_flight and error > self.config.tracking_limit_m:
            why = f"position error {error:.3f} m at t = {ft:.2f} s"
            raise FlightEnded(Outcome.TRACKING_DIVERGED, why)

    def _add_fuel(self, ft: float, in_mission: bool, u_norm: float) -> None:
        """Fuel used: each mission tick's ``|u|`` held until the next tick (s).

        Integrated over the real tick spacing, so a late tick (a loaded
        machine) does not drop the fuel it used.
        """
        last = self._fuel_tick
        if last is not None:
            self.log.fuel_used += last[1] * (ft - last[0])
        self._fuel_tick = (ft, u_norm) if in_mission else None

    def _check_faults(self, t: float) -> None:
        if self.stop.is_set() and self.log.armed_t is None:
            raise FlightEnded(Outcome.INTERRUPTED, "interrupted before take-off")
        silent = t - (self.state.last_telemetry_t or 0.0)
        if silent > self.config.telemetry_timeout_s:
            raise FlightEnded(
                Outcome.TELEMETRY_LOST, f"no telemetry for {silent:.3f} s"
            )
        if not self._in_flight:
            return
        age = self.observer.estimate(t).age_s
        if age > self.config.stale_limit_s:
            raise FlightEnded(Outcome.ESTIMATOR_STALE, f"no mocap fix for {age:.3f} s")
        if self.state.mode != "OFFBOARD":
            raise FlightEnded(Outcome.OFFBOARD_LOST, f"vehicle in {self.state.mode}")

    # ---- I/O -----------------------------------------------------------------

    def _receive(self, timeout_s: float) -> None:
        wall = time.monotonic()
        for rx in self.link.recv(max(0.0, timeout_s)):
            self.state.accept(rx, wall)
        if self.target_link is not None and self.state.clock.synced:
            for rx in self.target_link.recv(0.0):
                self.target.accept(rx, self.state.clock.now())
        self.rejections.follow("decode:", self.link.codec.rejected)

    def _ingest_fixes(self) -> None:
        for fix in self.state.take_fixes():
            if not self.observer.initialized:
                self.observer.initialize(fix.t, fix.position_world)
                continue
            self.observer.update(fix.t, fix.position_world)

    def _accel(self) -> np.ndarray:
        """The observer's input: u + g in flight, zero while resting on the ground."""
        if not self._in_flight and self.state.landed is not False:
            return np.zeros(3)
        return vehicle_accel_world(self._last_u, self.mission.gravity)

    def _now(self, clock_now: float | None = None) -> float:
        """Vehicle time now: the clock, never behind the newest fused fix."""
        now = self.state.clock.now() if clock_now is None else clock_now
        return max(now, self.observer.t or now)

    def _yaw(self) -> float:
        return self.state.yaw_world or 0.0

    def _send_setpoint(self, t: float, sp: Setpoint) -> None:
        self._last_u = sp.u_world
        self.link.send(SetAttitudeTarget(
            time_boot_ms=int(t * 1000), target_system=self.state.system_id,
            target_component=1, type_mask=sp.type_mask,
            q_ned_frd=tuple(float(c) for c in sp.q_ned_frd), thrust=float(sp.thrust),
            rates_frd=(0.0, 0.0, float(sp.body_yaw_rate_frd)),
        ))  # fmt: skip

    def _send_command(self, command: int, params: tuple[float, ...]) -> None:
        values = {f"param{i + 1}": v for i, v in enumerate(params)}
        target = self.state.system_id
        msg = CommandLong(target_system=target, target_component=1, command=command,
                          **values)  # fmt: skip
        self.link.send(msg)

    def _command_until(self, command, params, done, outcome, setpoint) -> None:
        """Send ``command`` every RETRY_S, streaming, until ``done()``."""
        next_send = [0.0]

        def step(t: float) -> Setpoint:
            if t >= next_send[0]:
                self._send_command(command, params)
                next_send[0] = t + RETRY_S
            return setpoint(t)

        self._tick_until(lambda t: done(), self.config.mode_timeout_s, outcome,
                         f"command {command} not accepted", step)  # fmt: skip

    def _heartbeat(self, t: float) -> None:
        if t >= self._next_heartbeat:
            self._next_heartbeat = t + 1.0
            self._send_heartbeat()

    def _send_heartbeat(self) -> None:
        """An onboard computer's heartbeat (MAV_TYPE_ONBOARD_CONTROLLER)."""
        self.link.send(Heartbeat(type=18, autopilot=8, base_mode=0, custom_mode=0,
                                 system_status=4))  # fmt: skip
