"""Worker processes: every way a worker can end becomes a result, and the next call works."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rcr_sumo.errors import SimulationError
from rcr_sumo.sim.worker import run_in_worker

# targets must be importable by a spawned process: module-level functions


def add(a, b, *, scale=1):
    return (a + b) * scale


def segfault():
    os.kill(os.getpid(), signal.SIGSEGV)
    time.sleep(10)


def exit_hard():
    os._exit(3)


def fail():
    raise ValueError("bad episode")


def hang():
    time.sleep(600)


def wait_for_kill(pid_file):
    with open(pid_file, "w") as stream:
        stream.write(str(os.getpid()))
    time.sleep(600)


def unpicklable():
    return lambda: None


def allocate(mib):
    block = bytearray(mib * 1024 * 1024)
    return len(block)


def _then_a_normal_call_succeeds():
    after = run_in_worker(add, 2, 3, scale=10, timeout_s=60)
    assert after.ok and after.value == 50, after.failure


def test_a_normal_call_returns_its_value_and_peak_memory():
    result = run_in_worker(allocate, 64, timeout_s=60)
    assert result.ok and result.value == 64 * 1024 * 1024
    assert result.failure is None and result.exit_code == 0
    assert result.peak_rss_mib is not None and result.peak_rss_mib > 64


def test_a_segfault_is_a_failure():
    result = run_in_worker(segfault, timeout_s=60)
    assert not result.ok and "SIGSEGV" in result.failure
    assert result.exit_code == -signal.SIGSEGV
    _then_a_normal_call_succeeds()


def test_os_exit_is_a_failure():
    result = run_in_worker(exit_hard, timeout_s=60)
    assert not result.ok and "exit code 3" in result.failure and result.exit_code == 3
    _then_a_normal_call_succeeds()


def test_an_exception_is_a_failure_with_its_message():
    result = run_in_worker(fail, timeout_s=60)
    assert not result.ok and result.failure.startswith("ValueError: bad episode")
    assert result.cause.startswith("ValueError: bad episode") and "\n" not in result.cause
    assert "Traceback" in result.failure
    _then_a_normal_call_succeeds()


def test_a_hang_is_killed_at_the_timeout():
    started = time.perf_counter()
    result = run_in_worker(hang, timeout_s=2.0)
    assert not result.ok and result.failure.startswith("timeout")
    assert time.perf_counter() - started < 30
    _then_a_normal_call_succeeds()


def test_a_worker_killed_from_outside_is_a_failure(tmp_path):
    import threading

    pid_file = tmp_path / "pid"

    def kill_when_started():
        for _ in range(600):
            if pid_file.exists() and pid_file.read_text():
                os.kill(int(pid_file.read_text()), signal.SIGKILL)
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_when_started)
    killer.start()
    result = run_in_worker(wait_for_kill, str(pid_file), timeout_s=60)
    killer.join()
    assert not result.ok and "SIGKILL" in result.failure
    assert result.cause == "killed by SIGKILL"  # the one line a crash note keeps
    _then_a_normal_call_succeeds()


def test_an_unsendable_value_is_a_failure():
    result = run_in_worker(unpicklable, timeout_s=60)
    assert not result.ok and "could not be sent" in result.failure


def test_forkserver_works_too_and_bad_arguments_are_refused():
    assert run_in_worker(add, 1, 1, start_method="forkserver", timeout_s=60).value == 2
    with pytest.raises(SimulationError):
        run_in_worker(add, 1, 1, start_method="fork")
    with pytest.raises(SimulationError):
        run_in_worker(add, 1, 1, timeout_s=0)


PARENT = """
import sys
from rcr_sumo.sim.worker import run_in_worker
from tests.sim.test_worker import wait_for_kill
run_in_worker(wait_for_kill, sys.argv[1], timeout_s=600)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")
@pytest.mark.parametrize("parent_signal", [signal.SIGTERM, signal.SIGKILL])
def test_a_worker_dies_with_a_parent_killed_by_a_signal(tmp_path, parent_signal):
    # `rcr-sumo eval` stopped by SIGTERM left its workers stepping SUMO, orphaned
    pid_file = tmp_path / "pid"
    root = Path(__file__).resolve().parents[2]
    parent = subprocess.Popen([sys.executable, "-c", PARENT, str(pid_file)], cwd=root)
    worker_pid = None
    try:
        deadline = time.monotonic() + 60
        while not (pid_file.exists() and pid_file.read_text()):
            assert time.monotonic() < deadline and parent.poll() is None, "no worker started"
            time.sleep(0.05)
        worker_pid = int(pid_file.read_text())
        parent.send_signal(parent_signal)
        parent.wait(timeout=30)
        deadline = time.monotonic() + 10
        while _alive(worker_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(worker_pid)
    finally:
        parent.kill()
        parent.wait()
        if worker_pid is not None and _alive(worker_pid):
            os.kill(worker_pid, signal.SIGKILL)  # not left running when the check fails
