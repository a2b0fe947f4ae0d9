"""The figures a failed flight test's report quotes (`machine_load`)."""

import multiprocessing
import os
import time

import pytest
from machine_load import MachineLoad, runqueue_wait_s


def _spin(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


@pytest.mark.flight  # starts a process
def test_a_cpu_shared_with_a_busy_process_is_waited_for():
    """Both pinned to one CPU for 0.6 s: this thread waits a good part of it.

    Alone on it first: running is not waiting.
    """
    cpu = min(os.sched_getaffinity(0))
    mine = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    try:
        alone = runqueue_wait_s()
        _spin(0.3)
        alone = runqueue_wait_s() - alone
    finally:
        os.sched_setaffinity(0, mine)
    rival = multiprocessing.get_context("fork").Process(target=_spin, args=(0.8,))
    rival.start()
    try:
        os.sched_setaffinity(rival.pid, {cpu})
        os.sched_setaffinity(0, {cpu})
        before = MachineLoad.now()
        _spin(0.6)
        waited = runqueue_wait_s() - before.wait_s
        text = before.report(0.6)
    finally:
        os.sched_setaffinity(0, mine)
        rival.join(5)
    assert alone < 0.1 and waited > 0.1, (alone, waited)  # about half of 0.6 s
    assert "waited" in text and "load average" in text


def test_an_idle_thread_waits_for_no_cpu():
    before = runqueue_wait_s()
    time.sleep(0.2)
    assert runqueue_wait_s() - before < 0.1
