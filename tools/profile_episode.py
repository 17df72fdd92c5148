"""Profile: where one episode's loop spends its time, each part also over SUMO's own step.

    python tools/profile_episode.py SCENARIO [--episode 0] [--method reactive]
                                    [--stats OUT.pstats] [--read OUT.pstats ...]

Runs the episode in this process under ``cProfile`` (its log to a temporary folder) and
prints a row of cumulative seconds for the loop's parts: the navigator's step, the trigger
checks with their trials, the trials' plans, the Büchi translations, the replans, the DWA
and SUMO's ``simulation_step``; each part in brackets over that SUMO step of the same
profile, which no planner change touches, so rows of two trees (or two runs on a noisy
machine) compare by the brackets. ``--stats`` keeps the profile; ``--read`` prints the
rows of kept profiles instead of running anything.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rcr_sumo.evaluation.episode import EpisodeRequest, run_episode  # noqa: E402

# (label, file the function is in, function name)
PARTS = (
    ("loop", "evaluation/episode.py", "run"),
    ("navigator", "rcr_sumo/navigator.py", "step"),
    ("trigger + trials", "relaxation/policies.py", "relax_if_triggered"),
    ("trial plans", "relaxation/policies.py", "_plan_from_here"),
    ("Büchi translation", "ltl/buchi.py", "to_buchi"),
    ("replans", "navigation/planner.py", "replan"),
    ("DWA", "planning/dwa.py", "dwa_control"),
)
SUMO_STEP = ("~", "<built-in method libsumo._libsumo.simulation_step>")


def profile_episode(scenario: str, episode: int, method: str | None) -> pstats.Stats:
    with tempfile.TemporaryDirectory() as folder:
        request = EpisodeRequest(scenario, episode, folder, picture=False, method=method)
        profile = cProfile.Profile()
        profile.enable()
        result = run_episode(request)
        profile.disable()
    print(f"{Path(scenario).name} episode {episode}: {result.outcome.value}")
    return pstats.Stats(profile)


def cumulative_s(stats: pstats.Stats, file_end: str, name: str) -> tuple[float, int]:
    """(cumulative seconds, calls) of the functions ``name`` in files ending ``file_end``."""
    seconds, calls = 0.0, 0
    for (file, _, function), (_, primitive_calls, _, cumulative, _) in stats.stats.items():
        if file.endswith(file_end) and function == name:
            seconds += cumulative
            calls += primitive_calls
    return seconds, calls


def summary(stats: pstats.Stats) -> str:
    sumo_s, _ = cumulative_s(stats, *SUMO_STEP)
    cells = []
    for label, file_end, name in PARTS:
        seconds, calls = cumulative_s(stats, file_end, name)
        ratio = f" ({seconds / sumo_s:.2f})" if sumo_s > 0 else ""
        cells.append(f"{label} {seconds:.2f} s{ratio}, {calls} calls")
    cells.append(f"SUMO step {sumo_s:.2f} s")
    return " | ".join(cells)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?")
    parser.add_argument("--episode", type=int, default=0)
    parser.add_argument("--method", default=None, help="default: the scenario's")
    parser.add_argument("--stats", type=Path, help="keep the profile here")
    parser.add_argument("--read", type=Path, nargs="+", help="print kept profiles' rows")
    args = parser.parse_args()
    if args.read:
        for path in args.read:
            print(f"{path}: {summary(pstats.Stats(str(path)))}")
        return
    if args.scenario is None:
        parser.error("a scenario is needed (or --read)")
    stats = profile_episode(args.scenario, args.episode, args.method)
    if args.stats is not None:
        stats.dump_stats(str(args.stats))
    print(summary(stats))


if __name__ == "__main__":
    main()
