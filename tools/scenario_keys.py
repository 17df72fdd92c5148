"""Write the key reference of scenarios/README.md from the configuration dataclasses.

    python tools/scenario_keys.py          # rewrite the README's generated block
    python tools/scenario_keys.py --check  # exit 1 if it is out of date

The reference lists every table of a scenario file and every key (a field of the table's
dataclass), with the scenario's default and the comment the field carries in its source
(rcr_sumo/scenario/reference.py). Run it after adding or changing a configuration field.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rcr_sumo.scenario.reference import with_reference

README = Path(__file__).resolve().parents[1] / "scenarios" / "README.md"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check, write nothing")
    args = parser.parse_args(argv)
    text = README.read_text(encoding="utf-8")
    updated = with_reference(text)
    if args.check:
        if updated != text:
            print(f"{README} is out of date: run python tools/scenario_keys.py", file=sys.stderr)
            return 1
        return 0
    if updated != text:
        README.write_text(updated, encoding="utf-8")
        print(f"wrote {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
