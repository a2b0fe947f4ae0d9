"""What the machine did to a flight test that failed: run-queue wait, steal, load.

Flight tests fly the SITL accelerated, so a few hundred ms in which the
test process cannot run is seconds of vehicle time with no setpoint; a
timing failure then says nothing about the code. For each failed flight
test, `tests/conftest.py` adds a report section with what `MachineLoad`
read at the start and the end of the test's call: how long this process's
threads waited, runnable, for a CPU (``/proc/self/task/*/schedstat``), the
CPU time the hypervisor stole from this VM (``/proc/stat`` steal), and the
load average. Nothing runs in between: no thread is added (one would turn
the swarm planner's process pools from fork to forkserver, which starts
only in a process of one thread).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path


def runqueue_wait_s() -> float:
    """Seconds this process's live threads have waited, runnable, for a CPU."""
    total = 0
    for task in Path("/proc/self/task").iterdir():
        try:
            total += int((task / "schedstat").read_text().split()[1])
        except (OSError, IndexError, ValueError):  # a thread gone meanwhile
            continue
    return total * 1e-9


def steal_s() -> float | None:
    """CPU seconds stolen from this machine so far (all CPUs), or None."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


@dataclass(frozen=True)
class MachineLoad:
    """One reading of the counters; `report` takes the difference to now."""

    wait_s: float
    steal_s: float | None

    @classmethod
    def now(cls) -> MachineLoad:
        """The counters as they stand."""
        return cls(runqueue_wait_s(), steal_s())

    def report(self, call_s: float) -> str:
        """The report section's text for a call of ``call_s`` from this reading."""
        end = MachineLoad.now()
        stolen = (
            f"{end.steal_s - self.steal_s:.2f} s"
            if end.steal_s is not None and self.steal_s is not None
            else "unknown"
        )
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
        return (
            f"call {call_s:.1f} s; this process's threads waited "
            f"{end.wait_s - self.wait_s:.2f} s for a CPU; CPU stolen by the "
            f"hypervisor {stolen}; load average {load}"
        )
