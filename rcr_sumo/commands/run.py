"""``rcr-sumo run SCENARIO.toml``: one navigation episode in SUMO traffic, in a worker."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from rcr_sumo.caches import add_cache_dir_option, cache_root
from rcr_sumo.commands.output_paths import check_output_file, check_output_folder
from rcr_sumo.errors import ConfigError, InputError
from rcr_sumo.relaxation.config import METHODS
from rcr_sumo.sim.worker import DEFAULT_TIMEOUT_S

if TYPE_CHECKING:  # SUMO is imported when the command runs, not when the CLI is built
    from rcr_sumo.evaluation.episode import EpisodeOutcome

HELP = "run one navigation episode of a scenario in SUMO traffic; print and draw the result"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", type=Path, help="scenario file (scenarios/NAME.toml)")
    parser.add_argument(
        "--output",
        type=Path,
        default=None,
        metavar="DIR",
        help="folder for the log and the picture (default: the scenario's)",
    )
    parser.add_argument(
        "--episode",
        type=int,
        default=0,
        metavar="N",
        help="episode number: picks the sampled start and goal (default 0)",
    )
    parser.add_argument(
        "--method",
        default=None,
        metavar="M",
        help=f"relaxation method: {', '.join(METHODS)} or a policy class of your own, "
        "'package.module:Class' (default: the scenario's)",
    )
    parser.add_argument(
        "--in-process",
        action="store_true",
        help="run in this process instead of a worker (for debugging)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=DEFAULT_TIMEOUT_S,
        metavar="S",
        help=f"wall-clock limit of the worker in seconds (default {DEFAULT_TIMEOUT_S:g})",
    )
    add_cache_dir_option(parser)
    parser.add_argument(
        "--gui",
        action="store_true",
        help="run the episode in sumo-gui (the same episode, step for step), with the agent, "
        "its planned path, the regions its task forbids and the relaxed ones drawn",
    )
    parser.add_argument(
        "--gui-screenshot",
        type=Path,
        default=None,
        metavar="PNG",
        help="with --gui: save sumo-gui's view around the agent here (at the episode's end, "
        "or at --gui-screenshot-at)",
    )
    parser.add_argument(
        "--gui-screenshot-at",
        type=float,
        default=None,
        metavar="S",
        help="with --gui-screenshot: take it S seconds into the episode (its end if sooner)",
    )
    parser.add_argument(
        "--save-sumocfg",
        type=Path,
        default=None,
        metavar="PATH",
        help="write the episode's net, traffic and SUMO settings as PATH (a .sumocfg that "
        "plain sumo or sumo-gui opens; the files it names are copied beside it), and run "
        "nothing",
    )
    parser.add_argument(
        "--print-config",
        action="store_true",
        help="print the effective configuration (every key, defaults filled in, --method "
        "and --output applied) as a scenario file, and run nothing",
    )


def run(args: argparse.Namespace) -> int:
    from rcr_sumo.evaluation.episode import (
        EpisodeRequest,
        print_progress,
        run_episode,
        run_episode_isolated,
    )
    from rcr_sumo.scenario import config_toml, load_scenario

    if args.episode < 0:
        raise InputError(f"--episode must be zero or more, got {args.episode}")
    # Every mistake in the file, its map or the output folder is reported here, before the
    # worker starts (a worker's error would come back as a crash with a traceback).
    scenario = load_scenario(args.scenario)
    try:
        scenario = scenario.overridden(args.method)  # the method is checked here
    except ConfigError as error:
        raise InputError(f"--method {args.method!r}: must be {error.allowed}") from None
    if args.print_config:
        print(config_toml(scenario.overridden(args.method, args.output)), end="")
        return 0
    cache_dir = cache_root(args.cache_dir)
    if args.save_sumocfg is not None:
        return _save_sumocfg(scenario, args.save_sumocfg, cache_dir)
    gui = _gui_settings(args)
    if args.output is not None:
        check_output_folder(args.output, "--output")
    else:
        check_output_folder(scenario.output_dir, f"{scenario.path}: scenario.output")
    scenario.check_on_map(episodes=(args.episode,), cache_dir=cache_dir)
    request = EpisodeRequest(
        scenario_path=str(args.scenario),
        episode=args.episode,
        output_dir=str(args.output) if args.output else None,
        method=args.method,
        cache_dir=str(cache_dir),
        gui=gui,
    )
    if args.in_process:
        outcome = run_episode(request, print_progress)
    else:
        outcome = run_episode_isolated(request, timeout_s=args.timeout, progress=True)
    print(format_outcome(outcome))
    return 1 if outcome.crashed else 0


def _gui_settings(args: argparse.Namespace):
    """sumo-gui's settings for ``--gui`` (None without it), checked before the worker starts:
    a display, the program, the screenshot's folder."""
    if args.gui_screenshot is not None and not args.gui:
        raise InputError("--gui-screenshot needs --gui")
    if args.gui_screenshot_at is not None and args.gui_screenshot is None:
        raise InputError("--gui-screenshot-at needs --gui-screenshot")
    if args.gui_screenshot_at is not None and not args.gui_screenshot_at >= 0:
        raise InputError(f"--gui-screenshot-at must be zero or more, got {args.gui_screenshot_at}")
    if not args.gui:
        return None
    from rcr_sumo.sim.sumo.gui import GuiSettings, gui_program

    if args.gui_screenshot is not None:
        check_output_file(args.gui_screenshot, "--gui-screenshot")
    at_s = args.gui_screenshot_at
    settings = GuiSettings(screenshot_path=args.gui_screenshot, screenshot_at_s=at_s)
    gui_program()  # a display, and the program
    return settings


def _save_sumocfg(scenario, path: Path, cache_dir: Path) -> int:
    from rcr_sumo.evaluation.episode import prepare_traffic
    from rcr_sumo.sim.sumo.sumocfg import save_sumocfg

    check_output_file(path, "--save-sumocfg")
    if path.suffix != ".sumocfg":
        raise InputError(f"--save-sumocfg {path}: the file name must end in .sumocfg")
    traffic = prepare_traffic(scenario, cache_dir)
    written = save_sumocfg(path, scenario.net, traffic, scenario.sumo)
    print(f"wrote {path} (open it with sumo-gui -c {path}); beside it: "
          + ", ".join(p.name for p in written))
    return 0


def format_outcome(outcome: EpisodeOutcome) -> str:
    verdict = "success" if outcome.success else "failure"
    walked = ", ".join(f"{label} {metres:.1f}" for label, metres in outcome.distance_m.items())
    relaxed = ", ".join(outcome.relaxed_regions) or "none"
    closest = (
        f"{outcome.min_vehicle_distance_m:.2f} m"
        if outcome.min_vehicle_distance_m is not None
        else "no vehicle seen"
    )
    rows = [
        ("episode", outcome.episode_id),
        ("result", f"{outcome.reason} ({verdict})"),
        ("time", f"{outcome.time_s:.1f} s simulated, {outcome.wall_s:.1f} s wall"),
        ("walked", f"{outcome.path_length_m:.1f} m: {walked}"),
        ("relaxations", f"{outcome.relaxations}: {relaxed}"),
        (
            "safety",
            f"{outcome.collisions} collisions, {outcome.near_misses} near misses, "
            f"closest vehicle {closest}",
        ),
    ]
    if outcome.log_path:
        rows.append(("log", outcome.log_path))
    if outcome.picture_path:
        rows.append(("picture", outcome.picture_path))
    width = max(len(name) for name, _ in rows)
    return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
