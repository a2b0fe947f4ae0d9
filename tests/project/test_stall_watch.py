"""The stall watch that a failed flight test's report quotes (`stall_watch`)."""

import sys
import time

from stall_watch import STALL_S, StallWatch, steal_s


def test_a_held_gil_is_a_stall_and_the_report_names_it():
    watch = StallWatch()
    time.sleep(0.05)  # the thread is asleep in its tick
    start = time.monotonic()
    old = sys.getswitchinterval()
    sys.setswitchinterval(1.0)  # this thread keeps the GIL for the busy loop
    try:
        while time.monotonic() - start < 3 * STALL_S:
            pass
    finally:
        sys.setswitchinterval(old)
    time.sleep(0.05)  # the watch thread wakes up, late
    end = time.monotonic()
    stalls = watch.between(start - 0.05, end)
    assert stalls and max(d for _, d in stalls) > 1.5 * STALL_S
    text = watch.report(start - 0.05, end, steal_s())
    assert f"stalled {len(stalls)} times" in text and "ms at +" in text
    assert watch.between(end + 1.0, end + 2.0) == []
