"""Every fault of issue 6 against the SITL, one flight each, as one table.

    flock /tmp/sitl-flight.lock python tools/fault_matrix.py [--only WORD]

Flies Table 4.2 (SITL cf1-2014 at 3x, the runner of ``offboard fly``) once
per fault and prints, per fault: the runner's outcome; the time to
failsafe (vehicle s from the last setpoint the vehicle received to its
AUTO.LAND, from the SITL's log and tlog; "-" when it never needed one);
the mission's tracking RMS; and the data lost (what a kill cost the
runner's tlog and recording, from their last records; "none" when the
files were closed normally and read back). Takes a few minutes; it is a
tool, not a test (the tests assert the same things, with bounds).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from fault_checks import (
    failsafe_time,
    setpoint_stamps,
    sitl_events,
    tlog_record_times,
)
from fly_harness import SPEED, sitl_and_runner
from hostile import HostileDatagrams
from ports import free_udp_port
from udp_relay import Relay

from offboard.demo.sitl_process import DEMO_PROFILE, start_sitl, stop_sitl
from offboard.flight.config import FlyConfig
from offboard.flight.runner import Runner
from offboard.recording import read_recording
from protocol.signing import write_signing_key


@dataclass
class Row:
    """One line of the table."""

    fault: str
    outcome: str
    failsafe_s: float | None
    rms_m: float
    data_lost: str


def _sitl(port: int, tlog: Path, err) -> subprocess.Popen:
    """The cf1-2014 SITL at the mission's start, sending to ``port``, with a tlog."""
    return start_sitl([f"udpout:127.0.0.1:{port}"], [(-1.0, -1.0, 0.0)], stderr=err,
                      stdout=None, profile=DEMO_PROFILE, speed=SPEED, seed=1,
                      extra=["--tlog", str(tlog)])  # fmt: skip


def _failsafe_after_last_setpoint(events, sitl_tlog: Path) -> float | None:
    t_fs = failsafe_time(events)
    if t_fs is None or not sitl_tlog.exists():
        return None
    received = setpoint_stamps(sitl_tlog)
    received = received[received <= t_fs]
    return t_fs - received.max() if len(received) else None


def _files_intact(tlog: Path) -> str:
    """After a normal exit: the runner's tlog reads back (pymavlink)."""
    return f"none ({len(tlog_record_times(tlog))} tlog records)"


def in_process(name: str, *sitl_args: str, during=None, **config) -> Row:
    """A flight with the runner in this process; ``during(flight)`` runs alongside."""
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        with tempfile.TemporaryFile(mode="w+") as err:
            with sitl_and_runner("table_4_2", *sitl_args, "--tlog", str(d / "s.tlog"),
                                 sitl_stderr=err, tlog=d / "r.tlog",
                                 **config) as flight:  # fmt: skip
                if during is None:
                    summary = flight.runner.run().to_json()
                else:
                    summary = during(flight)
                time.sleep(1.0)  # the vehicle's reaction gets into its log
            err.seek(0)
            events = sitl_events(err.read())
        fs = _failsafe_after_last_setpoint(events, d / "s.tlog")
        if summary["outcome"] == "completed":
            fs = None
        outcome = summary["outcome"]
        if summary.get("reason"):
            outcome += f": {summary['reason']}"
        return Row(name, outcome, fs, summary["tracking_rms_m"],
                   _files_intact(d / "r.tlog"))  # fmt: skip


def fuzzed(flight) -> dict:
    """Hostile datagrams from the vehicle's address at 2,000/s (relay)."""
    relay = flight.relay
    hostile = HostileDatagrams(1, 3, lambda: relay.vehicle_t)
    thread, out = flight.run_in_thread()
    while thread.is_alive():
        for _ in range(20):
            relay.inject(hostile.next())
        time.sleep(0.01)
    return out


def fuzz_row() -> Row:
    """The fuzz row needs a relay between the SITL and the runner."""
    holder: dict[str, Relay] = {}

    def via(port: int) -> int:
        holder["r"] = Relay(port)
        return holder["r"].port

    def during(flight):
        flight.relay = holder["r"]
        return fuzzed(flight)

    try:
        row = in_process("hostile datagrams 2000/s (fuzz)", sitl_sends_to=via,
                         during=during)  # fmt: skip
        row.fault += f", {holder['r'].injected} sent"
        return row
    finally:
        if "r" in holder:
            holder["r"].close()


def killed_runner(sig: int) -> Row:
    """``offboard fly`` (a process) signalled mid-mission."""
    name = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}.get(sig, "SIGKILL")
    port = free_udp_port()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        fly = subprocess.Popen(
            [sys.executable, "-m", "offboard", "fly", "table_4_2", "--connect",
             f"udpin:127.0.0.1:{port}", "--tlog", str(d / "r.tlog"), "--record",
             str(d / "r.rrd"), "--json"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        err = tempfile.TemporaryFile(mode="w+")
        sitl = _sitl(port, d / "s.tlog", err)
        try:
            for line in fly.stderr:
                if " s mission " in line:
                    break
            time.sleep(0.3)
            sent = time.time()
            os.kill(fly.pid, sig)
            out, _ = fly.communicate(timeout=60)
            time.sleep(1.5)
        finally:
            stop_sitl(fly)
            stop_sitl(sitl)
        err.seek(0)
        events = sitl_events(err.read())
        err.close()
        rec = read_recording(d / "r.rrd")
        records = tlog_record_times(d / "r.tlog")
        if sig == signal.SIGKILL:
            received = setpoint_stamps(d / "s.tlog").max()
            lost = (f"tlog {1e3 * (sent - records[-1]):.0f} ms, recording "
                    f"{1e3 * (received - rec.flown_t[-1]) / SPEED:.0f} ms")  # fmt: skip
            outcome = f"killed (exit {fly.returncode})"
        else:
            lost = "none" if rec.outcome is not None else "recording not closed!"
            outcome = f"{rec.outcome['outcome'] if rec.outcome else '?'} (exit " \
                      f"{fly.returncode})"  # fmt: skip
        fs = _failsafe_after_last_setpoint(events, d / "s.tlog")
        return Row(f"runner {name} mid-mission", outcome,
                   fs if sig == signal.SIGKILL else None, math.nan, lost)  # fmt: skip


def takeover_row() -> Row:
    """SIGKILL in the hold, then a new runner against the descending vehicle."""
    port = free_udp_port()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        fly = subprocess.Popen(
            [sys.executable, "-m", "offboard", "fly", "table_4_2", "--connect",
             f"udpin:127.0.0.1:{port}"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        err = tempfile.TemporaryFile(mode="w+")
        sitl = _sitl(port, d / "s.tlog", err)
        try:
            for line in fly.stderr:
                if " s hold " in line:
                    break
            fly.kill()
            fly.wait(timeout=10)
            time.sleep(0.3)
            runner = Runner(FlyConfig("table_4_2", connect=f"udpin:127.0.0.1:{port}",
                                      tlog=d / "r2.tlog"))  # fmt: skip
            summary = runner.run().to_json()
            time.sleep(0.5)
        finally:
            stop_sitl(fly)
            stop_sitl(sitl)
        err.seek(0)
        events = sitl_events(err.read())
        err.close()
        fs = _failsafe_after_last_setpoint(events, d / "s.tlog")
        armed = sum(text == "armed" for _, text in events)
        return Row(f"runner killed, restarted: takeover (armed {armed}x)",
                   summary["outcome"], fs, summary["flight_rms_m"],
                   _files_intact(d / "r2.tlog"))  # fmt: skip


def sitl_killed_row() -> Row:
    """The vehicle process dies mid-mission: the runner's named outcome."""

    def during(flight):
        thread, out = flight.run_in_thread()
        while not any(" s mission " in line for line in flight.log):
            time.sleep(0.01)
        flight.sitl.kill()
        thread.join(timeout=10)
        return out

    row = in_process("SITL SIGKILL mid-mission", during=during)
    row.failsafe_s = None
    return row


def signing_row(tmp: Path) -> Row:
    """Runner signed with the wrong key: the vehicle hears nothing it accepts."""
    good, bad = tmp / "good.key", tmp / "bad.key"
    write_signing_key(good)
    write_signing_key(bad)
    return in_process("runner signed with a wrong key", "--signing-key", str(good),
                      signing_key=bad, connect_timeout_s=3.0)  # fmt: skip


def faults(tmp: Path) -> list[tuple[str, Callable[[], Row]]]:
    """(name, how to fly it) for every fault, in the table's order."""
    cuts = {"before arming": "1.0:4.0", "in take-off": "3.8:6.5",
            "mid-mission": "7.5:10.0", "in landing": "14.8:17.0"}  # fmt: skip
    rows: list[tuple[str, Callable[[], Row]]] = [
        ("clean", lambda: in_process("none (reference flight)")),
        ("fuzz", fuzz_row),
        ("link", lambda: in_process("link 20 % loss, 20 ms +- 5 ms", "--loss", "0.2",
                                    "--latency", "0.02", "--jitter", "0.005")),
        ("dup", lambda: in_process("link 10 % duplicated, 10 % reordered",
                                   "--duplicate", "0.1", "--reorder", "0.1")),
    ]  # fmt: skip
    for phase, window in cuts.items():
        rows.append((f"cut {phase}", lambda p=phase, w=window: in_process(
            f"link cut {p} ({w} s)", "--outage", w)))  # fmt: skip
    for ms in (50, 200, 1000):
        w = f"7.5:{7.5 + ms / 1000:g}"
        rows.append((f"mocap {ms}", lambda ms=ms, w=w: in_process(
            f"mocap dropout {ms} ms", "--mocap-outage", w)))  # fmt: skip
    rows += [
        ("sigint", lambda: killed_runner(signal.SIGINT)),
        ("sigterm", lambda: killed_runner(signal.SIGTERM)),
        ("sigkill", lambda: killed_runner(signal.SIGKILL)),
        ("takeover", takeover_row),
        ("sitl kill", sitl_killed_row),
        ("signing", lambda: signing_row(tmp)),
    ]
    return rows


def _fmt(row: Row) -> str:
    fs = "-" if row.failsafe_s is None else f"{row.failsafe_s:.3f} s"
    rms = "-" if not math.isfinite(row.rms_m) else f"{1e3 * row.rms_m:.1f} mm"
    return f"| {row.fault} | {row.outcome} | {fs} | {rms} | {row.data_lost} |"


def main() -> int:
    """Fly every fault and print the table (Markdown)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--only", help="run only the faults whose key contains this")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        chosen = [(k, f) for k, f in faults(Path(tmp)) if not a.only or a.only in k]
        rows = []
        for key, fly in chosen:
            t0 = time.monotonic()
            try:
                row = fly()
            except Exception as exc:  # noqa: BLE001 - a table row, not a crash
                row = Row(
                    key, f"ERROR {type(exc).__name__}: {exc}", None, math.nan, "?"
                )
            rows.append(row)
            print(f"{_fmt(row)}  ({time.monotonic() - t0:.0f} s)", file=sys.stderr)
    print("| fault | outcome | time to failsafe | tracking RMS | data lost |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(_fmt(row))
    return 0


if __name__ == "__main__":
    sys.exit(main())
