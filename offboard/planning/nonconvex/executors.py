"""Where the decomposed swarm SCP solves its vehicles' subproblems.

Every iteration hands a batch of `vehicle_program.Task` s per worker to an
existing parallel engine and waits for all of them; nothing here schedules
by itself:

- ``"process"``: a `concurrent.futures.ProcessPoolExecutor` (one worker
  per core, at most one per vehicle). Each worker builds its vehicles'
  programs once (`vehicle_program.init_worker`) and reuses them for every
  iteration of the plan. Workers are forked when this process runs a single
  thread, otherwise started by a fork server (forking a threaded process is
  unsafe).
- ``"thread"``: a `concurrent.futures.ThreadPoolExecutor` on one shared
  workspace (no process is started: what the unit tests use).
- ``"inline"``: in this thread, one task after the other.
- ``"auto"`` (the default): "process" for swarms of at least
  `PROCESS_FROM` vehicles when the machine has a core to spare besides
  this process (1-minute load average at most cores - 1), else "inline":
  a handful of subproblems take less than starting workers, and on a busy
  machine the workers only take turns (``tools/bench_swarm.py`` on 2
  shared cores: the pool no faster than inline). The plan is the same
  either way; only the time differs.
- an address ``"tcp://host:port"`` or ``"dask://host:port"``: a Dask
  ``distributed`` cluster (the optional ``[cluster]`` extra), through
  ``Client.get_executor()``, the same `concurrent.futures` interface; the
  missions are sent to the workers once, with each batch referring to them.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

from offboard.mission.model import Mission
from offboard.planning.nonconvex.vehicle_program import (
    Outcome,
    Task,
    Workspace,
    init_worker,
    solve_in_cluster,
    solve_tasks,
)

EXECUTORS = ("auto", "process", "thread", "inline")
"""The named executors (an address selects a Dask cluster)."""

PROCESS_FROM = 16
"""``"auto"`` uses worker processes from this many vehicles up."""


def spare_cores() -> float:
    """Cores idle besides this process's, by the 1-minute load average."""
    try:
        load = os.getloadavg()[0]
    except OSError:  # not available: assume none to spare
        return 0.0
    return cores() - 1 - load


def cores() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _balanced(tasks: list[Task], parts: int) -> list[list[Task]]:
    """``tasks`` in ``parts`` batches of similar work (rows), largest first."""
    batches: list[list[Task]] = [[] for _ in range(max(1, parts))]
    load = [0] * len(batches)
    for t in sorted(tasks, key=lambda t: -t.rows.size):
        k = load.index(min(load))
        batches[k].append(t)
        load[k] += 1 + t.rows.size / 50
    return [b for b in batches if b]


class SubproblemPool:
    """Solves each iteration's tasks on one engine (a context manager).

    Attributes:
        kind: "process", "thread", "inline" or "dask".
        workers: how many tasks run at once.
    """

    def __init__(self, missions: tuple[Mission, ...], executor: str = "auto") -> None:
        self.missions = missions
        self._executor: Executor | None = None
        self._workspace = Workspace(missions)
        self._call: Callable[[list[Task]], Any] = self._inline
        kind = executor
        if executor == "auto":
            many = len(missions) >= PROCESS_FROM and cores() > 1
            kind = "process" if many and spare_cores() >= 0 else "inline"
        if kind == "process":
            self._start_processes()
        elif kind == "thread":
            self.workers = min(cores(), len(missions))
            for i in range(len(missions)):  # built before the threads share them
                self._workspace.vehicle(i)
            self._executor = ThreadPoolExecutor(self.workers)
        elif kind == "inline":
            self.workers = 1
        elif "://" in executor:
            kind = "dask"
            self._start_dask(executor)
        else:
            raise ValueError(
                f"executor = {executor!r}: expected one of {', '.join(EXECUTORS)} "
                "or a Dask scheduler address (tcp://host:port)"
            )
        self.kind = kind

    def _start_processes(self) -> None:
        self.workers = min(cores(), len(self.missions))
        method = "fork" if threading.active_count() == 1 else "forkserver"
        if method not in multiprocessing.get_all_start_methods():
            method = "spawn"
        self._executor = ProcessPoolExecutor(
            self.workers,
            mp_context=multiprocessing.get_context(method),
            initializer=init_worker,
            initargs=(self.missions,),
        )

    def _start_dask(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise ValueError(
                f"executor = {address!r}: a cluster needs the [cluster] extra "
                "(pip install 'offboard[cluster]', Dask distributed)"
            ) from exc
        client = Client(address.replace("dask://", "tcp://"))
        self._client = client
        self.workers = max(1, sum(client.nthreads().values()))
        # one future for the whole tuple, on every worker
        self._shared = client.scatter([self.missions], broadcast=True)[0]
        self._executor = client.get_executor(pure=False)

    def _inline(self, batch: list[Task]) -> list[Outcome]:
        return solve_tasks(batch, self._workspace)

    def solve(self, tasks: list[Task]) -> list[Outcome]:
        """Every task's outcome, in the order of ``tasks``."""
        if self._executor is None:
            return self._inline(tasks)
        batches = _balanced(tasks, self.workers)
        if self.kind == "thread":
            results = self._executor.map(self._inline, batches)
        elif self.kind == "dask":
            results = self._executor.map(
                solve_in_cluster, [self._shared] * len(batches), batches
            )
        else:
            results = self._executor.map(solve_tasks, batches)
        by_vehicle = {o.vehicle: o for part in results for o in part}
        return [by_vehicle[t.vehicle] for t in tasks]

    def close(self) -> None:
        """Stop the workers (and the cluster client)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
            self._client = None

    def __enter__(self) -> SubproblemPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
