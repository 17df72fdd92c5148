"""Many episodes of one scenario: every method on the same episode numbers, in parallel.

The same episode number gives the same start and goal for every method (the scenario
samples endpoints by its sampling seed and the episode number, not the method), so a
batch of methods x episodes compares the methods on the same start/goal pairs.

Each episode runs in a process of its own (:func:`run_episode_retrying`: isolated, and run
once more if its worker died), so a SUMO crash is one failed episode. Locally, ``workers``
threads each wait on one such process at a time; on a Dask cluster, each task does the
same inside a Dask worker. A batch resumes: an episode whose complete log is already in
the output folder is not run again.
"""

from __future__ import annotations

import math
import multiprocessing
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from rcr_sumo.errors import ConfigError, InputError, RcrError, RecordingError
from rcr_sumo.evaluation.episode import EpisodeRequest, crashed_outcome, run_episode_retrying
from rcr_sumo.evaluation.outcome import EpisodeOutcome, episode_id
from rcr_sumo.recording.reader import read_episode_log
from rcr_sumo.relaxation.config import METHODS
from rcr_sumo.relaxation.plugins import is_plugin_name, load_policy_class
from rcr_sumo.scenario import Scenario
from rcr_sumo.sim.worker import DEFAULT_TIMEOUT_S

CONNECT_TIMEOUT_S = 20.0
DASK_MISSING = (
    "the Dask scheduler needs dask.distributed, which is not installed: "
    "pip install 'rcr-sumo[batch]'"
)

OutcomeCallback = Callable[[EpisodeOutcome], None]


@dataclass(frozen=True)
class BatchJob:
    """One episode of a batch: the request and the log it will leave."""

    request: EpisodeRequest
    scenario: str  # the scenario's name (not the file's)
    episode_id: str
    log_path: Path


def parse_methods(text: str) -> tuple[str, ...]:
    """``"reactive,full"`` -> ``("reactive", "full")``; unknown or repeated names are errors."""
    methods = tuple(name.strip() for name in text.split(",") if name.strip())
    if not methods:
        raise InputError("--methods names no method")
    for name in methods:
        if not is_plugin_name(name):
            continue
        try:  # a user's class that fails to load: one line, before any job
            load_policy_class(name)
        except ConfigError as error:
            raise InputError(f"--methods: {name!r}: must be {error.allowed}") from None
    unknown = [name for name in methods if name not in METHODS and not is_plugin_name(name)]
    if unknown:
        raise InputError(
            f"unknown method {', '.join(map(repr, unknown))}; choose from: {', '.join(METHODS)}"
            " or a policy class of your own, 'package.module:Class'"
        )
    if len(set(methods)) != len(methods):
        raise InputError(f"--methods names a method twice: {text}")
    return methods


def batch_jobs(
    scenario: Scenario,
    methods: Sequence[str],
    n_episodes: int,
    output_dir: Path,
    *,
    first_episode: int = 0,
    pictures: bool = False,
    cache_dir: Path | None = None,
) -> list[BatchJob]:
    """One job per method and episode number, episode-major (so that an interrupted batch
    has compared the methods on the episodes it reached).

    ``cache_dir`` is the cache root every worker uses; None lets each worker take its own
    (rcr_sumo.caches: a Dask worker on another machine has another home folder)."""
    if n_episodes < 1:
        raise InputError(f"--episodes must be 1 or more, got {n_episodes}")
    if first_episode < 0:
        raise InputError(f"--first-episode must be zero or more, got {first_episode}")
    output_dir = Path(output_dir).resolve()  # workers may run elsewhere: no relative paths
    jobs = []
    for episode in range(first_episode, first_episode + n_episodes):
        for method in methods:
            request = EpisodeRequest(
                scenario_path=str(Path(scenario.path).resolve()),
                episode=episode,
                output_dir=str(output_dir),
                method=method,
                record=True,
                picture=pictures,
                cache_dir=str(Path(cache_dir).resolve()) if cache_dir is not None else None,
            )
            ident = episode_id(scenario.name, method, episode)
            jobs.append(BatchJob(request, scenario.name, ident, output_dir / f"{ident}.mcap"))
    return jobs


def has_complete_log(path: Path) -> bool:
    """The log exists under its final name and reads as complete (closed, with a result).

    Reads the analysis topics only (milliseconds for an episode), no scenes.
    """
    if not path.is_file():
        return False
    try:
        return read_episode_log(path).complete
    except RecordingError:
        return False


def split_done(jobs: Iterable[BatchJob]) -> tuple[list[BatchJob], list[BatchJob]]:
    """(jobs still to run, jobs whose complete log exists)."""
    todo, done = [], []
    for job in jobs:
        (done if has_complete_log(job.log_path) else todo).append(job)
    return todo, done


# --- running --------------------------------------------------------------------------------
def run_local(
    jobs: Sequence[BatchJob],
    workers: int,
    *,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    on_outcome: OutcomeCallback | None = None,
) -> list[EpisodeOutcome]:
    """Run the jobs ``workers`` at a time, each in its own process; outcomes in job order.

    Threads suffice to drive the processes: each only waits on its worker's pipe.
    """
    if workers < 1:
        raise InputError(f"--workers must be 1 or more, got {workers}")
    outcomes: dict[int, EpisodeOutcome] = {}
    pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="episode")
    try:
        futures = {
            pool.submit(run_episode_retrying, job.request, timeout_s): index
            for index, job in enumerate(jobs)
        }
        for future in as_completed(futures):
            index = futures[future]
            outcome = future.result()
            outcomes[index] = outcome
            if on_outcome is not None:
                on_outcome(outcome)
    except BaseException:
        # Ctrl-C: start no further episode (the running ones get the terminal's SIGINT too)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return [outcomes[i] for i in range(len(jobs))]


def _import_dask_client():
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise RcrError(DASK_MISSING) from None
    return Client, as_completed


def _worker_may_fork() -> bool:
    # A daemonic process may not start children: Dask's nanny starts daemonic workers
    # unless told otherwise, and then run_episode_isolated could not isolate episodes.
    return not multiprocessing.current_process().daemon


def check_dask_workers(client) -> None:
    """Refuse, before any episode, a cluster whose workers cannot start episode processes."""
    verdicts = client.run(_worker_may_fork)
    if not verdicts:
        raise RcrError(f"the Dask scheduler {client.scheduler.address} has no workers")
    daemonic = sorted(address for address, ok in verdicts.items() if not ok)
    if daemonic:
        raise RcrError(
            f"Dask workers {', '.join(daemonic)} are daemonic processes and cannot start "
            "episode processes; start them with DASK_DISTRIBUTED__WORKER__DAEMON=False"
        )


def run_dask(
    jobs: Sequence[BatchJob],
    scheduler: str | object,
    *,
    max_in_flight: int | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    on_outcome: OutcomeCallback | None = None,
) -> list[EpisodeOutcome]:
    """Run the jobs as Dask tasks (one per episode) on ``scheduler``: an address, or a
    ``LocalCluster``-like object; at most ``max_in_flight`` at a time (None: all submitted,
    the cluster's threads set the pace). The workers need rcr-sumo installed and the
    scenario and output folder at the same paths (a shared file system)."""
    if max_in_flight is not None and max_in_flight < 1:
        raise InputError(f"--workers must be 1 or more, got {max_in_flight}")
    Client, dask_as_completed = _import_dask_client()
    try:
        client = Client(scheduler, set_as_default=False, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as error:
        raise RcrError(f"cannot reach the Dask scheduler {scheduler}: {error}") from None
    with client:
        check_dask_workers(client)
        waiting = iter(range(len(jobs)))
        index_of: dict = {}
        running = dask_as_completed(loop=client.loop)

        def submit_next() -> None:
            index = next(waiting, None)
            if index is None:
                return
            job = jobs[index]
            future = client.submit(
                run_episode_retrying,
                job.request,
                timeout_s,
                # unique per submission: a key seen before could hand back an old result
                key=f"episode-{job.episode_id}-{uuid.uuid4().hex[:8]}",
            )
            index_of[future.key] = index
            running.add(future)

        for _ in range(max_in_flight or len(jobs)):
            submit_next()
        outcomes: dict[int, EpisodeOutcome] = {}
        for future in running:
            index = index_of[future.key]
            outcome = _dask_outcome(future, jobs[index])
            outcomes[index] = outcome
            future.release()
            submit_next()
            if on_outcome is not None:
                on_outcome(outcome)
    return [outcomes[i] for i in range(len(jobs))]


def _dask_outcome(future, job: BatchJob) -> EpisodeOutcome:
    """The task's outcome; a task Dask itself lost (its worker died) is a crashed episode."""
    try:
        return future.result()
    except RcrError:
        raise  # a user's mistake, raised in the task: the batch's error, not a crash
    except Exception as error:  # noqa: BLE001 - any task failure is that episode's failure
        return crashed_outcome(job.request, f"Dask task failed: {type(error).__name__}: {error}")


# --- progress -------------------------------------------------------------------------------
# How long an episode takes, at most: its time limit at this wall per simulated second, plus
# the start (process, imports, the map, the traffic). Downtown episodes that ran to a 300 s
# limit took 15-17 s of loop wall alone, and the paper's rounds of 40 downtown episodes
# (600 s limit) on 2 workers took 10-15 min (BENCHMARKS.md). Most episodes end before
# their limit, so an estimate from these errs long (town10hd's rounds took half of it).
WALL_PER_SIMULATED_S = 0.055
EPISODE_START_S = 3.0


def rough_episode_wall_s(time_limit_s: float) -> float:
    return EPISODE_START_S + WALL_PER_SIMULATED_S * time_limit_s


def rough_duration(seconds: float) -> str:
    """``6400`` -> ``"1 h 47 min"``, ``720`` -> ``"12 min"``, ``40`` -> ``"40 s"``."""
    if seconds < 90:
        return f"{max(1, round(seconds))} s"
    minutes = round(seconds / 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min" if hours else f"{minutes} min"


def rough_estimate(n_episodes: int, time_limit_s: float, workers: int | None) -> str:
    """How long ``n_episodes`` take on ``workers`` (None: a cluster of unknown size), said
    as the rough upper estimate it is."""
    per_episode_s = rough_episode_wall_s(time_limit_s)
    basis = (
        f"its {time_limit_s:g} s time limit at {WALL_PER_SIMULATED_S:g} s of wall per simulated "
        f"s, plus {EPISODE_START_S:g} s to start; less where episodes end early"
    )
    if workers is None:
        return (
            f"{n_episodes} episodes, roughly {rough_duration(per_episode_s)} per episode and "
            f"worker ({basis})"
        )
    total_s = math.ceil(n_episodes / workers) * per_episode_s
    return (
        f"{n_episodes} episodes, roughly {rough_duration(total_s)} on {workers} workers "
        f"(up to {rough_duration(per_episode_s)} an episode: {basis})"
    )


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}"


class BatchProgress:
    """done/total, successes and ETA on a stream: rewritten in place on a terminal, one line
    per finished episode otherwise (logs of a cluster job stay readable)."""

    def __init__(self, total: int, stream: IO[str] | None = None, clock=time.monotonic):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.started_s = clock()
        self.done = 0
        self.successes = 0
        self.crashes = 0
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def eta_s(self) -> float:
        if self.done == 0:
            return math.inf
        elapsed_s = self.clock() - self.started_s
        return elapsed_s / self.done * (self.total - self.done)

    def line(self, outcome: EpisodeOutcome | None = None) -> str:
        text = (
            f"[{self.done}/{self.total}] successes {self.successes}"
            f"{f', crashed {self.crashes}' if self.crashes else ''}"
            f"  elapsed {_clock(self.clock() - self.started_s)}  ETA {_clock(self.eta_s())}"
        )
        if outcome is not None:
            verdict = "ok  " if outcome.success else ("CRASH" if outcome.crashed else "fail")
            text += f"  {verdict} {outcome.episode_id}: {outcome.reason} ({outcome.wall_s:.1f} s)"
        return text

    def __call__(self, outcome: EpisodeOutcome) -> None:
        self.done += 1
        self.successes += bool(outcome.success)
        self.crashes += bool(outcome.crashed)
        if self._tty:
            end = "\n" if self.done == self.total else ""
            self.stream.write("\r\x1b[K" + self.line(outcome) + end)
        else:
            self.stream.write(self.line(outcome) + "\n")
        self.stream.flush()
