"""``rcr-sumo analyze LOGS...``: episode logs in, the paper's Table 1 (and CSVs, plots) out.

A log that cannot be used (cut short, damaged, not an rcr-sumo log, a mix of versions) is a
line on stderr; the rest is analysed all the same. Only nothing readable at all is an error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import IO, TYPE_CHECKING

from rcr_sumo.caches import add_cache_dir_option, cache_root
from rcr_sumo.commands.output_paths import check_output_file, check_output_folder
from rcr_sumo.errors import InputError

if TYPE_CHECKING:  # pandas is imported when the command runs, not when the CLI is built
    from rcr_sumo.analysis.load import LogSet

HELP = (
    "read episode logs: print the paper's Table 1 per map and method, how episodes ended and a "
    "paired comparison of the methods; write CSVs and plots"
)
CSV_TABLES = ("episodes", "steps", "relaxations")
DEFAULT_REFERENCE = "reactive"  # compared with where the logs have it, silently skipped if not


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "logs", nargs="+", type=Path, metavar="LOGS", help="episode logs (.mcap) or folders"
    )
    parser.add_argument(
        "--csv",
        type=Path,
        default=None,
        metavar="DIR",
        help="write episodes.csv, steps.csv, relaxations.csv, table1.csv, outcomes.csv, "
        "kerb_waits.csv and paired.csv into DIR",
    )
    parser.add_argument(
        "--plots",
        type=Path,
        default=None,
        metavar="DIR",
        help="write Fig. 7-style charts and trajectory overlays per map (PNG) into DIR",
    )
    parser.add_argument(
        "--over",
        choices=("all", "successful"),
        default="all",
        help="average the violation distances over all episodes (default) or successful ones",
    )
    parser.add_argument(
        "--reference",
        default=None,
        metavar="METHOD",
        help="the method the others are compared with, pair by pair (default: reactive); "
        "it must be one of the logs' methods",
    )
    parser.add_argument(
        "--figure6",
        type=Path,
        default=None,
        metavar="PNG",
        help="the paper's Fig. 6 from the logs of one start/goal pair (one per method): their "
        "walks and relaxed regions over the map into PNG, and each method's decisions printed",
    )
    add_cache_dir_option(parser)  # the plots draw over the maps' semantic rasters


def run(args: argparse.Namespace) -> int:
    # before reading the logs, which can take minutes
    if args.csv is not None:
        check_output_folder(args.csv, "--csv")
    if args.plots is not None:
        check_output_folder(args.plots, "--plots")
    if args.figure6 is not None:
        check_output_file(args.figure6, "--figure6")
    drawn = args.plots is not None or args.figure6 is not None
    cache_dir = cache_root(args.cache_dir) if drawn else None
    analyze(
        args.logs,
        over=args.over,
        reference=args.reference,
        csv_dir=args.csv,
        plots_dir=args.plots,
        figure6_path=args.figure6,
        cache_dir=cache_dir,
    )
    return 0


def analyze(
    paths,
    *,
    over: str = "all",
    reference: str | None = None,
    csv_dir: Path | None = None,
    plots_dir: Path | None = None,
    figure6_path: Path | None = None,
    cache_dir: Path | None = None,
    out: IO[str] | None = None,
    err: IO[str] | None = None,
) -> LogSet:
    """Load, report problems on ``err``; print Table 1, the outcomes, the kerb waits and
    the paired comparison with ``reference`` on ``out``; write CSVs and plots; with
    ``figure6_path``, the logs of one pair drawn there and their decisions printed.

    ``reference`` None compares with reactive where the logs have it. Raises RecordingError
    (an RcrError) when no log at all is readable, InputError for a ``reference`` method
    the logs do not have and, with ``figure6_path``, for logs of more than one pair.
    """
    from rcr_sumo.analysis.compare import kerb_wait_table, outcome_table, paired_comparison
    from rcr_sumo.analysis.load import load_logs
    from rcr_sumo.analysis.tables import format_table, table1

    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    wants_steps = plots_dir is not None or csv_dir is not None or figure6_path is not None
    logs = load_logs(paths, steps=wants_steps)
    for problem in logs.problems:
        print(f"warning: {' '.join(problem.split())}", file=err)  # one line each
    reference = _reference_method(logs, reference)
    if figure6_path is not None:
        from rcr_sumo.analysis.figure6 import one_pair

        one_pair(logs)  # before any table: logs of several pairs are one line, no output
    table = table1(logs.episodes, over=over)
    complete = int(logs.episodes["complete"].sum())
    print(
        f"{complete} complete episode logs of {len(logs.episodes)} read "
        f"(violation distances averaged over {over} episodes)",
        file=out,
    )
    out.write(format_table(table))
    outcomes = outcome_table(logs.episodes)
    print("\nHow the episodes ended (logs per outcome):", file=out)
    out.write(format_table(outcomes))
    waits = kerb_wait_table(logs.episodes)
    if len(waits):
        print("\nSeconds per episode held at kerbs, by the crossing guard's reason:", file=out)
        out.write(format_table(waits))
    paired = paired_comparison(logs.episodes, reference)
    if len(paired):
        print(
            f"\n{reference} against each method on the start/goal pairs both ran (episodes that "
            "reached the goal; McNemar's exact test on the pairs only one solved):",
            file=out,
        )
        out.write(format_table(paired))
    else:
        print(f"\nno paired comparison: no map has complete {reference} episodes", file=out)
    if csv_dir is not None:
        extra = {"outcomes": outcomes, "kerb_waits": waits, "paired": paired}
        for path in write_csvs(logs, table, csv_dir, extra):
            print(f"wrote {path}", file=out)
    if plots_dir is not None:
        from rcr_sumo.analysis.plots import write_plots  # matplotlib only when asked

        for path in write_plots(
            logs.episodes, logs.steps, plots_dir, over=over, cache_dir=cache_dir
        ):
            print(f"wrote {path}", file=out)
    if figure6_path is not None:
        _print_figure6(logs, figure6_path, cache_dir, out)
    out.flush()
    return logs


def _print_figure6(logs: LogSet, path: Path, cache_dir: Path | None, out: IO[str]) -> None:
    from rcr_sumo.analysis.figure6 import (
        decision_table,
        figure6,
        format_plain,
        method_table,
        one_pair,
    )

    episodes = one_pair(logs)
    print("\nFig. 6: each method on this start/goal pair:", file=out)
    out.write(format_plain(method_table(episodes, logs.relaxations)))
    print("\nFig. 6: the relaxation decisions (the scores of the region chosen, - beyond the "
          "candidates logged; the best candidates the log keeps, by the method's ranking; "
          "d_robot -: no plan):", file=out)  # fmt: skip
    out.write(format_plain(decision_table(episodes, logs.relaxations, logs.candidates)))
    print(f"wrote {figure6(logs, path, cache_dir=cache_dir)}", file=out)


def _reference_method(logs: LogSet, reference: str | None) -> str:
    """The method to compare with: the one asked for, which the logs must have."""
    if reference is None:
        return DEFAULT_REFERENCE
    methods = sorted({str(method) for method in logs.episodes["method"].dropna()})
    if reference not in methods:
        raise InputError(
            f"--reference {reference}: no log of that method; the logs' methods are "
            f"{', '.join(methods) or 'none'}"
        )
    return reference


def write_csvs(logs: LogSet, table, folder: Path, extra: dict | None = None) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    frames = {name: getattr(logs, name) for name in CSV_TABLES} | {"table1": table}
    frames |= extra or {}
    written = []
    for name, frame in frames.items():
        path = folder / f"{name}.csv"
        partial = path.with_name(f".{path.name}.partial")
        frame.to_csv(partial, index=False)
        partial.replace(path)  # a half-written CSV never sits under the final name
        written.append(path)
    return written
