"""What a user scripts with (a notebook, a study): scenarios, episodes, logs as tables.

    import rcr_sumo
    result = rcr_sumo.run("scenarios/grid-cross.toml", method="zero",
                          settings={"robot.max_speed_mps": 1.2})
    result.trajectory      # the log's step table (pandas), one row per control step
    result.decisions       # one row per relaxation
    rcr_sumo.load_logs("out/grid-cross")   # many logs into the analysis tables

``settings`` change any key of the scenario file, as the file would: dotted keys
(``"robot.max_speed_mps"``, ``"agent.sample.seed"``) or nested tables (``{"robot":
{"max_speed_mps": 1.2}}``); ``None`` removes a key (back to its default). The changed
scenario is read again as a whole, so a bad setting is the same one line a bad file gives
(a :class:`~rcr_sumo.errors.ScenarioError`, prefixed ``settings:``), raised here, before any
episode starts. An episode runs in a worker process (``in_process=True``: here); a crash
there is a failed episode (``result.outcome.crashed``), not an exception.

This module sits above the commands (it reuses their checks of an output folder); the
package's ``__init__`` imports it lazily, so ``import rcr_sumo`` stays light.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from rcr_sumo.analysis.load import STEP_COLUMNS, LogSet, load_logs
from rcr_sumo.caches import cache_root
from rcr_sumo.commands.output_paths import check_output_folder
from rcr_sumo.errors import InputError, RecordingError, ScenarioError
from rcr_sumo.evaluation.episode import (
    EpisodeRequest,
    print_progress,
    run_episode_isolated,
)
from rcr_sumo.evaluation.episode import run_episode as _run_here
from rcr_sumo.evaluation.outcome import EpisodeOutcome
from rcr_sumo.scenario import Scenario, load_scenario, read_scenario
from rcr_sumo.sim.worker import DEFAULT_TIMEOUT_S

__all__ = ["EpisodeResult", "LogSet", "Scenario", "load_logs", "make_scenario", "run"]


@dataclass(frozen=True)
class EpisodeResult:
    """One episode: its outcome, and its log read back as tables (empty if it kept none)."""

    outcome: EpisodeOutcome  # success, reason, metres per label, relaxations, safety, ...
    trajectory: pd.DataFrame  # the log's step table: t_s, x_m, y_m, speed_mps, to_goal_m, ...
    decisions: pd.DataFrame  # one row per relaxation: t_s, method, region, label, scores
    candidates: pd.DataFrame  # every candidate each decision considered
    log_path: Path | None
    problems: tuple[str, ...] = field(default=())  # what the log reader found amiss

    @property
    def success(self) -> bool:
        return self.outcome.success


def make_scenario(data: Mapping[str, Any], folder: str | Path = ".", name: str = "scenario"):
    """A :class:`Scenario` from a dict shaped as a scenario file (``{"scenario": {"net":
    ...}, "agent": {...}}``); its relative paths start at ``folder``, and ``name`` stands
    for the file's name (the default of ``scenario.name``)."""
    path = Path(folder).resolve() / f"{name}.toml"
    return read_scenario(path, _plain(data, "data"))


def with_settings(scenario: Scenario, settings: Mapping[str, Any]) -> Scenario:
    """``scenario`` with ``settings`` applied to its file's content, read again (see the
    module docstring)."""
    if not settings:
        return scenario
    content = copy.deepcopy(dict(scenario.raw))
    for key, value in _dotted(settings):
        _set(content, key, value)
    try:
        return read_scenario(scenario.path, content)
    except ScenarioError as error:
        raise ScenarioError(f"settings: {error}") from None


def run(
    scenario: str | Path | Scenario,
    *,
    method: str | None = None,
    episode: int = 0,
    seed: int | None = None,
    settings: Mapping[str, Any] | None = None,
    output: str | Path | None = None,
    in_process: bool = False,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    picture: bool = False,
    progress: bool = False,
    cache_dir: str | Path | None = None,
) -> EpisodeResult:
    """Run one episode of ``scenario`` (a file or a :class:`Scenario`) and read its log.

    ``method`` is ``relaxation.method`` (a built-in name or ``"package.module:Class"``),
    ``seed`` is ``scenario.seed`` (traffic and the random method), ``episode`` picks the
    sampled start and goal; ``settings`` change any other key. ``output``: the log's folder
    (default: the scenario's). ``picture``: also draw the episode as ``rcr-sumo run`` does.
    """
    if isinstance(episode, bool) or not isinstance(episode, int) or episode < 0:
        raise InputError(f"episode must be an integer >= 0, got {episode!r}")
    base = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    overrides = dict(_dotted(settings or {}))
    if method is not None:
        overrides["relaxation.method"] = method
    if seed is not None:
        overrides["scenario.seed"] = seed
    chosen = with_settings(base, overrides)
    if output is not None:
        chosen = chosen.overridden(output_dir=check_output_folder(output, "output"))
    else:
        check_output_folder(chosen.output_dir, f"{chosen.path}: scenario.output")
    cache = cache_root(cache_dir)
    chosen.check_on_map(episodes=(episode,), cache_dir=cache)  # in this process: one line
    request = EpisodeRequest(
        scenario_path=str(chosen.path),
        episode=episode,
        cache_dir=str(cache),
        picture=picture,
        scenario=chosen,
    )
    if in_process:
        outcome = _run_here(request, print_progress if progress else None)
    else:
        outcome = run_episode_isolated(request, timeout_s=timeout_s, progress=progress)
    return _result(outcome)


def _result(outcome: EpisodeOutcome) -> EpisodeResult:
    log_path = Path(outcome.log_path) if outcome.log_path else None
    try:
        logs = load_logs(log_path) if log_path else None
    except RecordingError as error:  # a crashed worker's log may be unreadable
        logs, problems = None, (str(error),)
    else:
        problems = logs.problems if logs else ()
    if logs is None:
        empty = pd.DataFrame(columns=STEP_COLUMNS)
        return EpisodeResult(outcome, empty, pd.DataFrame(), pd.DataFrame(), log_path, problems)
    return EpisodeResult(
        outcome, logs.steps, logs.relaxations, logs.candidates, log_path, problems
    )


def _plain(data: Any, where: str) -> dict:
    if not isinstance(data, Mapping):
        raise InputError(f"{where} must be a mapping of tables, got {type(data).__name__}")
    return copy.deepcopy(dict(data))


def _dotted(settings: Mapping[str, Any], prefix: str = ""):
    """(dotted key, value) pairs of ``settings``; a nested mapping is a table."""
    if not isinstance(settings, Mapping):
        raise InputError(f"settings must be a mapping, got {type(settings).__name__}")
    for key, value in settings.items():
        if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
            raise InputError(f"settings: {prefix}{key!r} is not a key (e.g. 'robot.max_speed_mps')")
        if isinstance(value, Mapping):
            yield from _dotted(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _set(content: dict, key: str, value: Any) -> None:
    """Set (``None``: remove) the dotted ``key`` in a scenario file's content."""
    *tables, name = key.split(".")
    table = content
    for depth, part in enumerate(tables):
        inner = table.setdefault(part, {})
        if not isinstance(inner, dict):
            where = ".".join(tables[: depth + 1])
            raise InputError(f"settings: {key!r}: {where} is a value, not a table")
        table = inner
    if value is None:
        table.pop(name, None)
    else:
        table[name] = list(value) if isinstance(value, tuple) else value
