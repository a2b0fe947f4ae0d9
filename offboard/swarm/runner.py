"""``offboard swarm``: fly the M vehicles of a swarm file together.

The swarm is planned jointly once (`offboard.planning.nonconvex.swarm`, with
the runner's thrust, tilt and jerk margins on every member), then one
`Runner` per vehicle flies its vehicle in its own process (forked, so the
M setpoint loops do not share one interpreter lock: four loops in threads
of one process reach about 80 of 100 setpoints/s on 2 cores), on its own
link (one ``--connect`` URL per vehicle: MAVLink, or CRTP through cflib,
``udp://HOST:PORT`` or a ``radio://`` URI each) with its own setpoint
stream, given its member's mission and the jointly planned mission plan instead
of planning alone (`offboard.flight.member.SwarmMember`). This process
supervises them.

Common start: each vehicle connects, arms and takes off by itself, then
hovers at its mission start (a ``wait`` segment); when all are there the
`StartGate` fixes one start instant and all missions begin together, so the
plans' shared time grid holds in flight.

Faults: when one vehicle's flight ends with any outcome but COMPLETED
(a fault, a rejected arm, a lost link) while others fly, every other
runner is interrupted, which makes it plan and fly a landing from where it
is and disarm; the failed vehicle's own failsafe lands it (the runner sent
NAV_LAND; over CRTP the Crazyflie's setpoint watchdog: level, then cut).
The same happens when the swarm has not assembled at the start within
``start_timeout_s`` (wall s), and on Ctrl-C. The straight-down landings of
an interrupted swarm are not deconflicted.

The summary has one ordinary flight summary per vehicle and the swarm's:
the closest approach of any two vehicles in flight (`offboard.swarm.separation`)
against the required and planned separation, per-vehicle tracking error
and achieved setpoint rate.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing as mp
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

from offboard.flight.config import FlyConfig
from offboard.flight.link import LinkKind
from offboard.flight.link.link_choice import link_kind
from offboard.flight.member import SwarmMember
from offboard.flight.outcome import Outcome
from offboard.flight.runner import Runner
from offboard.flight_plan import with_margins
from offboard.mission.model import MissionError
from offboard.mission.swarm import Swarm
from offboard.mission.swarm_file import load_swarm
from offboard.planning import Plan, PlannerSettings, plan_swarm
from offboard.planning.nonconvex.swarm import DEFAULT_METHOD
from offboard.planning.progress import announce_if_slow, swarm_line
from offboard.recording import FlightRecorder, record_swarm
from offboard.swarm.separation import SwarmPaths, Tracks, separation, swarm_paths
from offboard.swarm.start_gate import StartGate
from offboard.swarm.summary import MissingFlight, SwarmSummary, VehicleResult

SUPERVISE_S = 0.05
"""How often the supervisor looks at the runners, wall s."""
PACKET_LOG_SUFFIX = {LinkKind.MAVLINK: ".tlog", LinkKind.CRTP: ".crtplog"}
"""A vehicle's packet log in ``tlog_dir``: ``<name>.tlog`` or ``<name>.crtplog``."""


@dataclass(frozen=True)
class SwarmConfig:
    """Everything ``offboard swarm`` needs."""

    swarm: str
    connect: tuple[str, ...]
    """One link URL per vehicle, in the swarm file's order."""
    profile: str = "cf1-2014"
    method: str = DEFAULT_METHOD
    sysids: tuple[int, ...] | None = None
    rate_hz: float = 100.0
    tlog_dir: Path | None = None
    """Write each vehicle's packet log here (`packet_log_name`)."""
    record_dir: Path | None = None
    """Write ``flight-<name>.rrd`` per vehicle (the single-flight layout) and
    ``swarm.rrd`` (every vehicle under ``/vehicles/<name>``) here."""
    separation_margin_m: float = 0.05
    """Planned with this much more than the swarm's minimum separation, m (the
    vehicles track their plans to about 1-2 cm; the margin keeps the flown
    separation above the required one)."""
    start_timeout_s: float = 30.0
    """Wall s from the start of the flight until all must hover at their starts."""
    fly: dict | None = None
    """Further `FlyConfig` fields for every vehicle (e.g. ``hold_s``)."""


def packet_log_name(name: str, connect: str) -> str:
    """The file name of vehicle ``name``'s packet log, by its link's protocol."""
    return name + PACKET_LOG_SUFFIX[link_kind(connect)]


def plan_flown_swarm(
    swarm: Swarm,
    config: SwarmConfig,
    fly: FlyConfig,
    progress: Callable[[str], None] = lambda _text: None,
) -> tuple[tuple[Plan, ...], dict[str, object]]:
    """The joint plan of ``swarm`` with the runner's margins; plans and a summary.

    A plan that takes longer than `offboard.planning.progress.SLOW_S` says
    so on ``progress``. Every member gets the runner's thrust, tilt and jerk
    margins (as a single flight does, `offboard.flight_plan.with_margins`),
    and the separation is planned ``config.separation_margin_m`` wider than
    required.
    """
    tilt = math.radians(fly.tilt_margin_deg)
    flown = dataclasses.replace(
        swarm,
        min_separation_m=swarm.min_separation_m + config.separation_margin_m,
        missions=tuple(
            with_margins(m, fly.thrust_margin, tilt, fly.jerk_max)
            for m in swarm.missions
        ),
    )
    started = time.perf_counter()
    with announce_if_slow(swarm_line(flown, config.method), progress):
        joint = plan_swarm(flown, PlannerSettings(), method=config.method)
    info = {
        "method": config.method,
        "iterations": joint.iterations,
        "separation_planned_for_m": flown.min_separation_m,
        "min_separation_planned_m": joint.min_separation_m,
        "plan_s": time.perf_counter() - started,
    }
    return tuple(joint.plans), info


class SwarmFlight:
    """One flight of a swarm: M runners (bound to their links) and a supervisor."""

    def __init__(
        self,
        config: SwarmConfig,
        stop: threading.Event | None = None,
        progress: Callable[[str], None] | None = None,
        plans: Sequence[Plan] | None = None,
    ):
        """Load and plan the swarm, and open one link per vehicle.

        Args:
            config: the flight.
            stop: set to land every vehicle and end (Ctrl-C).
            progress: gets one line per event, prefixed with the vehicle's name.
            plans: mission plans to fly instead of the joint plan (one per
                vehicle, with the margins already applied).

        Raises:
            MissionError: a bad swarm file, or the wrong number of links.
        """
        self.config = config
        self.stop = stop or threading.Event()
        self.progress = progress or (lambda _text: None)
        self.swarm = load_swarm(config.swarm)
        names = self.swarm.vehicle_names
        m = self.swarm.size
        if len(config.connect) != m:
            expected = f"one link URL per vehicle ({m}: {', '.join(names)})"
            raise MissionError("--connect", list(config.connect), expected)
        base = FlyConfig(mission=config.swarm, profile=config.profile,
                         rate_hz=config.rate_hz, **(config.fly or {}))  # fmt: skip
        self.plan_info: dict[str, object] = {"method": "given"}
        if plans is None:
            plans, self.plan_info = plan_flown_swarm(
                self.swarm, config, base, self.progress
            )
        self.plans = tuple(plans)
        if config.tlog_dir is not None:
            config.tlog_dir.mkdir(parents=True, exist_ok=True)
        self.gate = StartGate(names)
        self._lines: mp.SimpleQueue = mp.get_context("fork").SimpleQueue()
        """The runner processes' progress lines, relayed to ``progress``."""
        self.tracks = Tracks(names)
        self.runners: list[Runner] = []
        try:
            for k, name in enumerate(names):
                self.runners.append(self._runner(k, name, base, plans[k]))
        except BaseException:
            self.close()
            raise

    def _runner(self, k: int, name: str, base: FlyConfig, plan: Plan) -> Runner:
        c = self.config
        fly = dataclasses.replace(
            base,
            connect=c.connect[k],
            sysid=c.sysids[k] if c.sysids else None,
            tlog=c.tlog_dir / packet_log_name(name, c.connect[k])
            if c.tlog_dir
            else None,
        )
        member = SwarmMember(
            name, self.swarm.missions[k], plan, self.gate, self.tracks.add
        )
        lines = self._lines
        stop = mp.get_context("fork").Event()
        return Runner(fly, stop, lambda text: lines.put(f"{name}: {text}"),  # type: ignore[arg-type]
                      member)  # fmt: skip

    def close(self) -> None:
        """Close every runner's link (a flight that never ran)."""
        for r in self.runners:
            r.vehicle.close()

    # ---- the flight ---------------------------------------------------------

    def run(self) -> SwarmSummary:
        """Fly every vehicle; the swarm summary. Never raises for a fault."""
        ctx = mp.get_context("fork")
        summaries: dict[str, VehicleResult] = {}
        children: dict[str, tuple[mp.Process, Connection]] = {}
        for r in self.runners:
            name = r.member.name  # type: ignore[union-attr]
            ours, theirs = ctx.Pipe(duplex=False)
            child = ctx.Process(target=self._fly_one, args=(r, theirs),
                                name=f"runner-{name}", daemon=True)  # fmt: skip
            child.start()
            theirs.close()
            if r.vehicle.kind is LinkKind.MAVLINK:
                r.link.close()  # our copy of the socket; the child flies on its own
            # over CRTP nothing is open before the child's connect
            children[name] = (child, ours)
        started = time.monotonic()
        reason = ""
        while len(summaries) < len(children):
            self._relay()
            for name, (child, conn) in children.items():
                if name not in summaries and conn.poll(SUPERVISE_S / len(children)):
                    self._collect(name, conn, summaries)
                elif name not in summaries and not child.is_alive():
                    summaries[name] = MissingFlight()
            if not reason:
                reason = self._why_abort(summaries, started)
                if reason:
                    self.progress(f"swarm: {reason}: landing every vehicle")
                    for r in self.runners:
                        r.stop.set()
        for child, _ in children.values():
            child.join(timeout=5)
        self._relay()
        return self._summary(summaries, reason)

    def _relay(self) -> None:
        while not self._lines.empty():
            self.progress(self._lines.get())

    def _fly_one(self, runner: Runner, conn: Connection) -> None:
        """In the runner's process: fly, then send the summary and the track.

        The vehicle's recorder is opened here, after the fork (a recorder
        runs threads, which a fork does not copy).
        """
        name = runner.member.name  # type: ignore[union-attr]
        if self.config.record_dir is not None:
            runner.recorder = FlightRecorder(
                self.config.record_dir / f"flight-{name}.rrd"
            )
        summary = runner.run()
        conn.send((summary, self.tracks.rows(name)))
        conn.close()

    def _collect(
        self, name: str, conn: Connection, summaries: dict[str, VehicleResult]
    ) -> None:
        try:
            summary, rows = conn.recv()
        except EOFError:
            summaries[name] = MissingFlight()
            return
        summaries[name] = summary
        self.tracks.extend(name, rows)

    def _why_abort(self, summaries: dict[str, VehicleResult], started: float) -> str:
        """Why the others must land now, or ""."""
        if self.stop.is_set():
            return "interrupted"
        for name, s in list(summaries.items()):
            if s.outcome is not Outcome.COMPLETED:
                word = s.outcome.value if isinstance(s.outcome, Outcome) else s.outcome
                return f"{name} ended {word} ({s.reason})"
        late = time.monotonic() - started > self.config.start_timeout_s
        if late and self.gate.start_wall is None:
            missing = set(self.swarm.vehicle_names) - set(self.gate.arrived)
            return (f"{', '.join(sorted(missing))} not at the start within "
                    f"{self.config.start_timeout_s:g} s")  # fmt: skip
        return ""

    def _summary(
        self, summaries: dict[str, VehicleResult], reason: str
    ) -> SwarmSummary:
        names = self.swarm.vehicle_names
        per = {n: summaries.get(n, MissingFlight("no_summary")) for n in names}
        completed = all(r.outcome is Outcome.COMPLETED for r in per.values())
        sep = separation(self.tracks)
        summary = SwarmSummary(
            completed=completed,
            reason=reason,
            swarm=self.swarm.name,
            vehicles=tuple(names),
            planner=self.plan_info,
            min_separation_required_m=self.swarm.min_separation_m,
            min_separation_flown_m=sep["mission"]["min_m"],  # type: ignore[index]
            separation=sep,
            per_vehicle=per,
        )
        if self.config.record_dir is not None:
            path = self.record(self.config.record_dir, summary.to_json())
            summary = dataclasses.replace(summary, recording=str(path))
        return summary

    def paths(self) -> SwarmPaths:
        """The flight's planned and flown paths on the common clock."""
        return swarm_paths(self.tracks, self.plans)

    def record(self, out_dir: Path, summary: dict[str, object]) -> Path:
        """Write ``swarm.rrd`` into ``out_dir``: every vehicle under its own path."""
        m = self.swarm.missions[0]
        room = (m.room_lower, m.room_upper)
        return record_swarm(out_dir / "swarm.rrd", self.paths(), room,
                            self.swarm.min_separation_m, summary)  # fmt: skip
