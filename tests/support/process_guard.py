"""The unit tier starts no process: a test that does must be marked ``flight``.

While a test that is not marked ``flight`` is set up, runs and is torn down
(module and session fixtures included, as they are set up in the first
test that needs them), `ProcessGuard` refuses to start Python in a child:
``subprocess.Popen`` (so ``subprocess.run``, ``check_output``, asyncio's
subprocesses, MAVSDK's server, ``offboard.demo.sitl_process``) raises
`ProcessInUnitTest` for the interpreter, any script (``#!``: console
scripts such as ``offboard``, ``sitl``, ``mavproxy.py``, ``rerun``, and
pyenv's shims) and any program installed with the Python packages
(``mavsdk_server``); ``os.fork`` (multiprocessing's fork) raises too. An
attempt is also recorded, so a test that swallows the error still fails
(`ProcessGuard.check`).

What it lets through on purpose: native system programs (an ELF binary
outside site-packages: ``uname``, ``fc-list``, ``ldconfig``, which
libraries run for themselves, e.g. matplotlib building its font cache on a
fresh machine), so the guard cannot fail a test for something it does not
do itself. What it cannot see: ``os.system``, ``os.posix_spawn`` and the
``exec`` family called directly, and a shell command line whose first word
is not the program (``sh -c "cd x && python ..."``); nothing in this
project starts processes that way.
"""

from __future__ import annotations

import os
import shlex
import shutil
import site
import subprocess
import sys
import sysconfig
from pathlib import Path
from typing import Any

MARKER = "flight"


class ProcessInUnitTest(RuntimeError):
    """A test of the unit tier tried to start a process."""


def program_of(args: Any, executable: Any = None, shell: bool = False) -> str:
    """The program ``subprocess.Popen(args, executable=..., shell=...)`` starts."""
    if executable is not None and not shell:
        return os.fsdecode(executable)
    if isinstance(args, str | bytes | os.PathLike):
        first = os.fsdecode(args)
    else:
        first = os.fsdecode(args[0]) if args else ""
    if shell:  # the shell runs the command line's first word
        words = shlex.split(first)
        return words[0] if words else ""
    return first


def _package_dirs() -> list[Path]:
    dirs = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    dirs |= set(site.getsitepackages()) | {site.getusersitepackages()}
    return [Path(d).resolve() for d in dirs]


def starts_python(program: str) -> bool:
    """Whether ``program`` is Python, a script, or installed with the packages.

    A program that cannot be found is let through (``Popen`` raises
    ``FileNotFoundError`` for it anyway).
    """
    found = program if os.sep in program else shutil.which(program)
    if not found or not os.path.isfile(found):
        return False
    path = Path(found).resolve()
    if path == Path(sys.executable).resolve() or path.name.startswith("python"):
        return True
    if any(path.is_relative_to(d) for d in _package_dirs()):
        return True
    try:
        with path.open("rb") as f:
            return f.read(2) == b"#!"
    except OSError:  # not readable: not a script we could have started
        return False


class ProcessGuard:
    """Refuse to start Python while active; remember every attempt."""

    def __init__(self, nodeid: str) -> None:
        self.nodeid = nodeid
        self.attempts: list[str] = []
        self._popen_init = subprocess.Popen.__init__
        self._fork = os.fork

    def _refuse(self, what: str) -> ProcessInUnitTest:
        self.attempts.append(what)
        return ProcessInUnitTest(
            f"{self.nodeid} {what} but is not marked {MARKER}: mark it "
            f"@pytest.mark.{MARKER} (the unit tier, -m 'not {MARKER}', starts "
            "no process) or do the work in-process"
        )

    def __enter__(self) -> ProcessGuard:
        guard, original = self, self._popen_init

        def popen_init(popen, args, *rest, **kwargs):
            program = program_of(args, kwargs.get("executable"), kwargs.get("shell"))
            if starts_python(program):
                raise guard._refuse(f"starts a process ({program})")
            original(popen, args, *rest, **kwargs)

        def fork():
            raise guard._refuse("forks")

        subprocess.Popen.__init__ = popen_init
        os.fork = fork
        return self

    def __exit__(self, *exc: object) -> None:
        subprocess.Popen.__init__ = self._popen_init
        os.fork = self._fork

    def check(self) -> None:
        """Raise if a process was attempted (even if the test caught the error)."""
        if self.attempts:
            raise ProcessInUnitTest(
                f"{self.nodeid} tried to start a process without the {MARKER} "
                f"marker: {'; '.join(self.attempts)}"
            )


ACTIVE: list[ProcessGuard] = []
"""The guard of the test phase running now (empty in a flight test)."""


def guarded_phase(nodeid: str, flight: bool):
    """A hook wrapper's body: run one test phase under a guard unless ``flight``."""
    if flight:
        return (yield)
    with ProcessGuard(nodeid) as guard:
        ACTIVE.append(guard)
        try:
            result = yield
        finally:
            ACTIVE.remove(guard)
    guard.check()
    return result
