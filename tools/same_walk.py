"""Do two runs of the same episodes walk the same way, step for step?

    python tools/same_walk.py BEFORE_DIR AFTER_DIR

For a change that should alter no trajectory (a refactor, a faster but identical search):
run the check episodes at both commits (``rcr-sumo run`` or ``rcr-sumo eval`` with the
same seeds), then compare every log present in both folders by file name. The step tables
(time, pose, speed, plan and waiting state as the recorder writes them) must be equal; the
episode's outcome too. Exit 0 when all match, 1 otherwise, with the first difference of each
log that differs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from rcr_sumo.analysis.load import load_logs


def _steps_by_file(folder: Path) -> dict[str, tuple[pd.DataFrame, str]]:
    found = {}
    for path in sorted(folder.glob("*.mcap")):
        logs = load_logs([path], steps=True)
        if logs.episodes.empty:
            continue
        outcome = str(logs.episodes.iloc[0].get("outcome", ""))
        found[path.name] = (logs.steps.reset_index(drop=True), outcome)
    return found


def _first_difference(before: pd.DataFrame, after: pd.DataFrame) -> str | None:
    """The first difference in the columns both tables have (a column one log format has
    and an older one lacks, all empty, is not a difference: the walk is the same)."""
    for frame, other in ((before, after), (after, before)):
        for column in frame.columns.difference(other.columns):
            if frame[column].astype(str).replace({"": None, "nan": None}).notna().any():
                return f"column {column} only on one side, and not empty"
    if len(before) != len(after):
        return f"{len(before)} steps vs {len(after)}"
    for column in before.columns.intersection(after.columns):
        left, right = before[column], after[column]
        if left.isna().all() != right.isna().all():
            continue  # a field the older log did not write (the loader fills it in empty)
        same = (left == right) | (left.isna() & right.isna())
        if not bool(same.all()):
            row = int((~same).to_numpy().nonzero()[0][0])
            return f"step {row}, {column}: {left.iloc[row]!r} vs {right.iloc[row]!r}"
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args(argv)
    before, after = _steps_by_file(args.before), _steps_by_file(args.after)
    common = sorted(set(before) & set(after))
    if not common:
        print("no episode log is in both folders", file=sys.stderr)
        return 1
    differing = 0
    for name in common:
        (steps_b, outcome_b), (steps_a, outcome_a) = before[name], after[name]
        problem = _first_difference(steps_b, steps_a)
        if problem is None and outcome_b != outcome_a:
            problem = f"outcome {outcome_b!r} vs {outcome_a!r}"
        print(f"{name}: {'same' if problem is None else 'DIFFERENT: ' + problem}")
        differing += problem is not None
    print(f"{len(common) - differing} of {len(common)} logs walk the same way")
    return 1 if differing else 0


if __name__ == "__main__":
    raise SystemExit(main())
