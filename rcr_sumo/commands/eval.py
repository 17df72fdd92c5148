"""``rcr-sumo eval SCENARIO``: every method on the same episodes, in parallel; then Table 1.

Each episode runs in its own process (a SUMO crash fails that episode only), ``--workers``
at a time here, or as Dask tasks on a cluster with ``--scheduler``. Episodes whose complete
log is already in the output folder are skipped, so an interrupted batch is resumed by
running the same command again.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from rcr_sumo.caches import add_cache_dir_option, cache_root
from rcr_sumo.commands.analyze import analyze
from rcr_sumo.commands.output_paths import check_output_folder
from rcr_sumo.errors import InputError
from rcr_sumo.sim.worker import DEFAULT_TIMEOUT_S

HELP = "run a batch of episodes (methods x episodes) in parallel, resumably; print Table 1"
DEFAULT_METHODS = "reactive,full,zero,random"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario file (scenarios/NAME.toml)")
    parser.add_argument(
        "--methods",
        default=DEFAULT_METHODS,
        metavar="A,B,...",
        help=f"relaxation methods, comma-separated (default {DEFAULT_METHODS})",
    )
    parser.add_argument(
        "--episodes", type=int, default=100, metavar="N", help="episodes per method (default 100)"
    )
    parser.add_argument(
        "--first-episode",
        type=int,
        default=0,
        metavar="K",
        help="number of the first episode (default 0): episodes K .. K+N-1",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="episodes at a time (default: the CPU count; with --scheduler: the cluster's)",
    )
    parser.add_argument(
        "--output",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder for the logs (default: the scenario's output folder)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the episodes on this Dask scheduler (needs rcr-sumo[batch])",
    )
    parser.add_argument(
        "--pictures", action="store_true", help="draw a picture of every episode (off: faster)"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall-clock limit of one episode in seconds (default {DEFAULT_TIMEOUT_S:g})",
    )
    add_cache_dir_option(parser)
    # Options of `rcr-sumo run` a user may try here: accepted by the parser only to say so.
    for option in RUN_ONLY_OPTIONS:  # with or without a value (--save-sumocfg PATH)
        parser.add_argument(option, nargs="?", const=True, default=None, help=argparse.SUPPRESS)


RUN_ONLY_OPTIONS = ("--gui", "--save-sumocfg")


def run(args: argparse.Namespace) -> int:
    # Imported here, not above: SUMO and scipy are seconds of imports the CLI's --help skips.
    from rcr_sumo.evaluation.batch import (
        BatchProgress,
        batch_jobs,
        parse_methods,
        rough_estimate,
        run_dask,
        run_local,
        split_done,
    )
    from rcr_sumo.scenario import load_scenario

    # Every mistake is reported here, before any episode starts.
    for option in RUN_ONLY_OPTIONS:
        if getattr(args, option.lstrip("-").replace("-", "_")) is not None:
            raise InputError(
                f"{option} is for `rcr-sumo run` (one episode): "
                f"rcr-sumo run {args.scenario} {option} ..."
            )
    methods = parse_methods(args.methods)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be 1 or more, got {args.workers}")
    if not args.timeout > 0:
        raise InputError(f"--timeout must be positive, got {args.timeout}")
    scenario = load_scenario(args.scenario)
    cache_dir = cache_root(args.cache_dir)  # a cache that cannot be written: said here
    output_dir = args.output if args.output is not None else scenario.output_dir
    if args.output is not None:
        check_output_folder(args.output, "--output")
    else:
        check_output_folder(scenario.output_dir, f"{scenario.path}: scenario.output")
    jobs = batch_jobs(
        scenario,
        methods,
        args.episodes,
        output_dir,
        first_episode=args.first_episode,
        pictures=args.pictures,
        cache_dir=args.cache_dir,
    )
    # The map's checks (and the first episode's sampled endpoints) before any worker: a
    # worker would stop the batch with the same error, after the others had started.
    scenario.check_on_map(episodes=(args.first_episode,), cache_dir=cache_dir)
    todo, done = split_done(jobs)
    workers = args.workers or (None if args.scheduler else os.cpu_count() or 1)
    where = f"Dask scheduler {args.scheduler}" if args.scheduler else f"{workers} workers"
    print(
        f"eval {scenario.name}: {len(jobs)} episodes ({len(methods)} methods x "
        f"{args.episodes}), {len(done)} already logged, {len(todo)} to run on {where}",
        file=sys.stderr,
        flush=True,
    )
    crashed = 0
    if todo:
        estimate = rough_estimate(len(todo), scenario.time_limit_s, workers)
        print(f"eval {scenario.name}: {estimate}", file=sys.stderr, flush=True)
        progress = BatchProgress(len(todo))
        if args.scheduler:
            outcomes = run_dask(
                todo,
                args.scheduler,
                max_in_flight=args.workers,
                timeout_s=args.timeout,
                on_outcome=progress,
            )
        else:
            outcomes = run_local(todo, workers, timeout_s=args.timeout, on_outcome=progress)
        crashed = sum(outcome.crashed for outcome in outcomes)
    analyze([Path(output_dir)])
    if crashed:
        print(
            f"eval: {crashed} episodes crashed (their logs are incomplete; "
            "run the command again to retry them)",
            file=sys.stderr,
        )
    return 1 if crashed else 0
