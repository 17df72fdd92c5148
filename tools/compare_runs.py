"""Two runs of the same episodes, before and after a change: each method against itself.

    python tools/compare_runs.py BEFORE_DIR AFTER_DIR [--labels before,after]

Both folders hold episode logs of the same scenario's start/goal pairs (``rcr-sumo eval``
with the same seeds), run at two commits. For each map and method: Table 1 and the kerb
waits of each run, how the episodes ended, and the pairs compared one by one (McNemar's
exact test on the pairs only one of the runs solved), all from ``rcr_sumo.analysis``.
"""

from __future__ import annotations

import argparse
import sys

import pandas as pd

from rcr_sumo.analysis.compare import kerb_wait_table, outcome_table, paired_comparison
from rcr_sumo.analysis.load import load_logs
from rcr_sumo.analysis.tables import format_table, table1


def _labelled(folder: str, label: str) -> pd.DataFrame:
    """The run's episodes, each method renamed ``method@label``."""
    logs = load_logs([folder], steps=False)
    for problem in logs.problems:
        print(f"{folder}: {problem}", file=sys.stderr)
    episodes = logs.episodes.copy()
    episodes["run_method"] = episodes["method"]
    episodes["method"] = episodes["method"].astype(str) + "@" + label
    return episodes


def compare(before: str, after: str, labels: tuple[str, str]) -> str:
    """The report as text (Markdown tables)."""
    runs = [_labelled(before, labels[0]), _labelled(after, labels[1])]
    episodes = pd.concat(runs, ignore_index=True)
    parts = [
        "Table 1:\n" + format_table(table1(episodes)),
        "How the episodes ended:\n" + format_table(outcome_table(episodes)),
        "Kerb waits:\n" + format_table(kerb_wait_table(episodes)),
    ]
    paired = []
    for method in sorted(set(runs[0]["run_method"]) & set(runs[1]["run_method"])):
        both = episodes[episodes["run_method"] == method]
        paired.append(paired_comparison(both, reference=f"{method}@{labels[0]}"))
    if paired:
        parts.append(
            "Each method after against itself before, pair by pair:\n"
            + format_table(pd.concat(paired, ignore_index=True))
        )
    return "\n\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", help="folder of the logs before the change")
    parser.add_argument("after", help="folder of the logs after the change")
    parser.add_argument("--labels", default="before,after", help="two names, comma-separated")
    args = parser.parse_args(argv)
    labels = tuple(args.labels.split(","))
    if len(labels) != 2 or not all(labels):
        parser.error("--labels takes two names, e.g. before,after")
    sys.stdout.write(compare(args.before, args.after, labels))
    return 0


if __name__ == "__main__":
    sys.exit(main())
