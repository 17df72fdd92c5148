"""Run one function in its own process, so a crash becomes a result instead of a lost batch.

libsumo runs SUMO inside the Python process: a segfault in ``simulationStep`` kills it, and
libsumo holds one simulation per process. :func:`run_in_worker` runs an episode function in
a fresh process (``spawn`` by default: nothing of the parent's libsumo state is inherited,
which ``fork`` after importing libsumo would risk) and always returns a
:class:`WorkerResult`: the function's value, or the reason it failed (its exception, the
signal or exit code that ended the process, or the timeout after which it was killed).
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing
import os
import resource
import signal
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcr_sumo.errors import SimulationError

START_METHODS = ("spawn", "forkserver")
DEFAULT_TIMEOUT_S = 3600.0  # an episode's wall-clock limit, unless told otherwise
_GRACE_S = 5.0  # for a worker that has sent its result to exit
_PR_SET_PDEATHSIG = 1  # linux/prctl.h


@dataclass(frozen=True)
class WorkerResult:
    """What became of one worker: ``ok`` with ``value``, or ``failure`` saying why not."""

    ok: bool
    value: Any = None
    failure: str | None = None
    cause: str | None = None  # the failure in one line: "killed by SIGKILL", "ValueError: x"
    exit_code: int | None = None  # negative: killed by that signal
    wall_s: float = 0.0
    peak_rss_mib: float | None = None  # the worker's ru_maxrss, when it reported it


def run_in_worker(
    function: Callable[..., Any],
    *args: Any,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    start_method: str = "spawn",
    **kwargs: Any,
) -> WorkerResult:
    """Call ``function(*args, **kwargs)`` in a new process and wait at most ``timeout_s``.

    ``function``, its arguments and its value must be picklable (a module-level function).
    Never raises for what happens inside the worker; the process is gone on return.
    """
    if start_method not in START_METHODS:
        raise SimulationError(f"start_method must be one of {START_METHODS}, got {start_method!r}")
    if not (timeout_s > 0 and math.isfinite(timeout_s)):
        raise SimulationError(f"timeout_s must be positive, got {timeout_s}")
    context = multiprocessing.get_context(start_method)
    receiver, sender = context.Pipe(duplex=False)
    process = context.Process(
        target=_worker_main,
        # a forkserver's children are the server's, not ours: only spawn's die with us
        args=(sender, os.getpid() if start_method == "spawn" else None, function, args, kwargs),
        daemon=True,
    )
    started = time.perf_counter()
    process.start()
    sender.close()  # only the child writes: EOF on our end means the child is gone
    try:
        message = _receive(receiver, timeout_s)
    finally:
        receiver.close()
    wall_s = time.perf_counter() - started
    if message is None:
        _stop(process)
        cause = f"timeout: no result after {timeout_s:g} s (worker killed)"
        return WorkerResult(False, failure=cause, cause=cause, exit_code=process.exitcode,
                            wall_s=wall_s)
    process.join(_GRACE_S)
    if process.is_alive():
        _stop(process)
    if message == "eof":
        code = process.exitcode
        cause = _describe_exit(code)
        return WorkerResult(False, failure=f"worker died: {cause}", cause=cause,
                            exit_code=code, wall_s=wall_s)
    status, payload, peak_rss_mib = message
    if status == "ok":
        return WorkerResult(True, value=payload, exit_code=process.exitcode, wall_s=wall_s,
                            peak_rss_mib=peak_rss_mib)
    cause = payload.splitlines()[0] if payload else "the worker reported an empty failure"
    return WorkerResult(False, failure=payload, cause=cause, exit_code=process.exitcode,
                        wall_s=wall_s, peak_rss_mib=peak_rss_mib)


def _receive(receiver, timeout_s: float):
    """The worker's message, "eof" if it died first, None on timeout."""
    try:
        if not receiver.poll(timeout_s):
            return None
        return receiver.recv()
    except (EOFError, OSError):
        return "eof"


def _stop(process) -> None:
    process.kill()
    process.join(_GRACE_S)


def _describe_exit(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code} before sending a result"


def _peak_rss_mib() -> float:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    # Linux reports KiB, macOS bytes
    return peak / (1024 * 1024) if sys.platform == "darwin" else peak / 1024


def _die_with_parent(parent_pid: int | None) -> None:
    """Have the kernel kill this worker when the process that started it dies (Linux).

    A daemon worker is stopped by the parent's exit handlers, but a parent killed by a
    signal (SIGTERM from a scheduler, SIGKILL) runs none, and its workers went on stepping
    SUMO for the rest of their episodes, orphaned. The signal is tied to the thread that
    started the worker, which waits for it to the end (:func:`run_in_worker`).
    """
    if parent_pid is None or not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        return  # no prctl here: the old behaviour
    if os.getppid() != parent_pid:  # it died before the request took effect
        os._exit(1)


def _worker_main(sender, parent_pid, function, args, kwargs) -> None:
    _die_with_parent(parent_pid)
    try:
        value = function(*args, **kwargs)
        message = ("ok", value, _peak_rss_mib())
    except BaseException as error:  # report everything: the parent decides what it means
        text = "".join(traceback.format_exception_only(type(error), error)).strip()
        message = ("error", f"{text}\n{traceback.format_exc()}", _peak_rss_mib())
    try:
        sender.send(message)
    except Exception as error:  # e.g. an unpicklable value
        sender.send(("error", f"result could not be sent: {error!r}", _peak_rss_mib()))
    finally:
        sender.close()
