"""``rcr-sumo analyze LOGS...``: episode logs in, the paper's Table 1 (and CSVs, plots) out.

A log that cannot be used (cut short, damaged, not an rcr-sumo log, a mix of versions) is a
line on stderr; the rest is analysed all the same. Only nothing readable at all is an error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import IO

from rcr_sumo.analysis.load import LogSet, load_logs
from rcr_sumo.analysis.tables import format_table, table1

HELP = "read episode logs: print the paper's Table 1 per map and method; write CSVs and plots"
CSV_TABLES = ("episodes", "steps", "relaxations")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "logs", nargs="+", type=Path, metavar="LOGS", help="episode logs (.mcap) or folders"
    )
    parser.add_argument(
        "--csv",
        type=Path,
        default=None,
        metavar="DIR",
        help="write episodes.csv, steps.csv, relaxations.csv and table1.csv into DIR",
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


def run(args: argparse.Namespace) -> int:
    analyze(args.logs, over=args.over, csv_dir=args.csv, plots_dir=args.plots)
    return 0


def analyze(
    paths,
    *,
    over: str = "all",
    csv_dir: Path | None = None,
    plots_dir: Path | None = None,
    out: IO[str] | None = None,
    err: IO[str] | None = None,
) -> LogSet:
    """Load, report problems on ``err``, print Table 1 on ``out``, write CSVs and plots.

    Raises RecordingError (an RcrError) when no log at all is readable.
    """
    out = out if out is not None else sys.stdout
    err = err if err is not None else sys.stderr
    wants_steps = plots_dir is not None or csv_dir is not None
    logs = load_logs(paths, steps=wants_steps)
    for problem in logs.problems:
        print(f"warning: {' '.join(problem.split())}", file=err)  # one line each
    table = table1(logs.episodes, over=over)
    complete = int(logs.episodes["complete"].sum())
    print(
        f"{complete} complete episode logs of {len(logs.episodes)} read "
        f"(violation distances averaged over {over} episodes)",
        file=out,
    )
    out.write(format_table(table))
    if csv_dir is not None:
        for path in write_csvs(logs, table, csv_dir):
            print(f"wrote {path}", file=out)
    if plots_dir is not None:
        from rcr_sumo.analysis.plots import write_plots  # matplotlib only when asked

        for path in write_plots(logs.episodes, logs.steps, plots_dir, over=over):
            print(f"wrote {path}", file=out)
    out.flush()
    return logs


def write_csvs(logs: LogSet, table, folder: Path) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    frames = {name: getattr(logs, name) for name in CSV_TABLES} | {"table1": table}
    written = []
    for name, frame in frames.items():
        path = folder / f"{name}.csv"
        partial = path.with_name(f".{path.name}.partial")
        frame.to_csv(partial, index=False)
        partial.replace(path)  # a half-written CSV never sits under the final name
        written.append(path)
    return written
