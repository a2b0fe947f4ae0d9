"""The unit tier starts no process, and the guard that keeps it so works.

The guard (``tests/support/process_guard.py``, wired in ``conftest.py``)
refuses to start Python in a test that is not marked ``flight``; these
tests check that it does, for what this project starts, and that it lets
through what libraries start for themselves and everything in ``flight``.
"""

import importlib.util
import multiprocessing
import shutil
import subprocess
import sys
from pathlib import Path

import process_guard
import pytest
from process_guard import ProcessInUnitTest, program_of, starts_python


def _swallowed_on_purpose() -> list[str]:
    """The attempts this test made and caught; cleared so the test can pass."""
    [guard] = process_guard.ACTIVE
    attempts, guard.attempts = guard.attempts, []
    return attempts


def test_a_unit_test_cannot_start_python():
    with pytest.raises(ProcessInUnitTest, match="not marked flight"):
        subprocess.run([sys.executable, "-c", "pass"], check=False)
    with pytest.raises(ProcessInUnitTest, match=r"starts a process \(.*python"):
        subprocess.Popen(f"{sys.executable} -c pass", shell=True)
    assert len(_swallowed_on_purpose()) == 2


def test_a_unit_test_cannot_fork():
    process = multiprocessing.get_context("fork").Process(target=int)
    with pytest.raises(ProcessInUnitTest, match="forks"):
        process.start()
    assert _swallowed_on_purpose() == ["forks"]


def test_a_caught_refusal_still_fails_the_test():
    """What the test catches stays recorded; `check` fails the phase with it."""
    try:
        subprocess.check_output([sys.executable, "-V"])
    except ProcessInUnitTest:
        pass
    [guard] = process_guard.ACTIVE
    with pytest.raises(ProcessInUnitTest, match="without the flight marker"):
        guard.check()
    _swallowed_on_purpose()


def test_native_system_programs_are_let_through():
    """What libraries run for themselves (uname, fc-list) is not a flight."""
    uname = shutil.which("uname")
    assert uname is not None
    assert not starts_python(uname)
    out = subprocess.run([uname, "-s"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "Linux"
    assert process_guard.ACTIVE[0].attempts == []


@pytest.mark.parametrize("name", ["offboard", "sitl", "mavproxy.py", "rerun"])
def test_every_program_the_flight_tier_starts_counts_as_python(name):
    """Console scripts (and pyenv's shims) are scripts; refused."""
    path = shutil.which(name)
    assert path is not None, f"{name} is installed with the test dependencies"
    assert starts_python(path) and starts_python(name)


def test_the_interpreter_and_installed_binaries_count_as_python():
    assert starts_python(sys.executable)
    assert starts_python("python3")
    mavsdk = importlib.util.find_spec("mavsdk")  # not imported: it warns
    assert mavsdk is not None and mavsdk.origin is not None
    server = Path(mavsdk.origin).parent / "bin" / "mavsdk_server"
    assert server.is_file() and starts_python(str(server))  # native, in site-packages


def test_the_program_is_read_as_popen_reads_it():
    assert program_of(["python", "-m", "sitl"]) == "python"
    assert program_of("python -m sitl", shell=True) == "python"
    assert program_of(["sh", "-c", "x"], executable="/bin/true") == "/bin/true"
    assert program_of(Path("/usr/bin/env")) == "/usr/bin/env"


@pytest.mark.flight
def test_a_flight_test_may_start_python():
    """No guard in the flight tier (this starts a process, so it is one)."""
    assert process_guard.ACTIVE == []
    out = subprocess.run([sys.executable, "-c", "print(6 * 7)"], capture_output=True,
                         text=True, check=True)  # fmt: skip
    assert out.stdout == "42\n"
