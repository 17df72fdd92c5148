"""Episode logs (MCAP) to pandas tables: one row per episode, per step, per relaxation.

``load_logs`` never drops a log silently: an unfinished or damaged log is a row with
``complete`` False (and its ``incomplete_reason``), and every file that could not be used
at all, every incomplete log, every duplicate and every mix of versions is a line in
``LogSet.problems`` naming the file. It raises only when nothing at all was readable.
Where an episode's worker died, the crash note it left (``NAME.crash.json``, see
``recording/crash_note.py``) gives the reason ("crashed: killed by SIGKILL"), also for an
episode that died before its log began.
"""

from __future__ import annotations

import json
import math
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rcr_sumo.errors import RecordingError
from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES
from rcr_sumo.recording.crash_note import CRASH_NOTE_SUFFIX, crashed_because, read_crash_note
from rcr_sumo.recording.log_file import PARTIAL_SUFFIX
from rcr_sumo.recording.reader import EpisodeLog, read_episode_log
from rcr_sumo.recording.records import STEP_FIELDS, Outcome

VERSION_KEYS = ("rcr_sumo_version", "log_format_version", "scenario_schema_version")
# The step message's fields (rcr_sumo.recording.records.StepRecord), after the episode's id.
STEP_COLUMNS = ("episode_id", *STEP_FIELDS)
RELAXATION_COLUMNS = (
    "episode_id",
    "t_s",
    "method",
    "region",
    "label",
    "s_d",
    "s_c",
    "s_s",
    "n_candidates",
    "d_robot_m",
    "d_min_m",
)
CANDIDATE_COLUMNS = (
    "episode_id",
    "t_s",
    "region",
    "label",
    "centre_x_m",
    "centre_y_m",
    "s_d",
    "s_c",
    "s_s",
    "chosen",
)
TASK_COLUMNS = ("episode_id", "t_s", "formula", "reason")
PLAN_COLUMNS = ("episode_id", "t_s", "regions", "n_regions", "cost_m", "reason")
_RESULT_COLUMNS = (
    "success",
    "reason",
    "time_s",
    "path_length_m",
    "relaxations",
    "collisions",
    "near_misses",
    "min_vehicle_distance_m",
)
_MAX_NAMED_FILES = 5


@dataclass(frozen=True)
class LogSet:
    """The loaded logs. ``episodes`` has one row per log read (complete or not)."""

    episodes: pd.DataFrame
    steps: pd.DataFrame
    relaxations: pd.DataFrame
    candidates: pd.DataFrame  # every candidate of every relaxation decision
    tasks: pd.DataFrame
    plans: pd.DataFrame
    problems: tuple[str, ...]

    @property
    def complete_episodes(self) -> pd.DataFrame:
        return self.episodes[self.episodes["complete"]]


# --- finding files --------------------------------------------------------------------------
def _is_log_name(path: Path) -> bool:
    return path.name.endswith(".mcap") or path.name.endswith(".mcap" + PARTIAL_SUFFIX)


def find_logs(paths_or_folders: Iterable[str | Path] | str | Path) -> tuple[list[Path], list[str]]:
    """Log files named or found (recursively) in folders, and problems met on the way.

    A file named explicitly is read whatever its name; in folders only ``*.mcap`` and
    ``*.mcap.partial`` are logs.
    """
    if isinstance(paths_or_folders, (str, Path)):
        paths_or_folders = [paths_or_folders]
    files: list[Path] = []
    problems: list[str] = []
    for item in map(Path, paths_or_folders):
        if item.is_dir():
            found = sorted(p for p in item.rglob("*") if p.is_file() and _is_log_name(p))
            orphans = _crash_notes_without_log(item)
            if not found and not orphans:
                problems.append(f"{item}: no episode logs (*.mcap) in this folder")
            files.extend(found)
            problems.extend(orphans)
        elif item.is_file():
            files.append(item)
        else:
            problems.append(f"{item}: no such file or folder")
    unique = list(dict.fromkeys(p.resolve() for p in files))
    return unique, problems


def _crash_notes_without_log(folder: Path) -> list[str]:
    """A line per crash note in ``folder`` whose episode left no log at all (its worker died
    before the recorder started): that episode would otherwise vanish from the analysis."""
    lines = []
    for note in sorted(folder.rglob("*" + CRASH_NOTE_SUFFIX)):
        log = note.with_name(note.name.removesuffix(CRASH_NOTE_SUFFIX) + ".mcap")
        if not (log.is_file() or log.with_name(log.name + PARTIAL_SUFFIX).is_file()):
            lines.append(f"{note}: crashed before its log began: {read_crash_note(log)}")
    return lines


# --- rows -----------------------------------------------------------------------------------
def _number(value) -> float:
    if value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _point(text) -> tuple[float, float]:
    """An ``[x, y]`` of the episode metadata (JSON text), NaNs if absent or malformed."""
    try:
        x_m, y_m = json.loads(text)
        return float(x_m), float(y_m)
    except (TypeError, ValueError):
        return math.nan, math.nan


def _seed(text: str):
    try:
        return int(text)
    except (TypeError, ValueError):
        return text


def _episode_row(log: EpisodeLog) -> dict:
    meta = log.episode
    row = {
        "episode_id": log.episode_id,
        "map": meta.get("map", ""),
        "method": meta.get("method", ""),
        "seed": _seed(meta.get("seed", "")),
        "episode": _number(meta.get("episode")),
    }
    for end in ("start", "goal"):  # where the episode's pair was sampled (or fixed)
        x_m, y_m = _point(meta.get(f"{end}_xy_m"))
        row[f"{end}_x_m"], row[f"{end}_y_m"] = x_m, y_m
    result = log.result or {}
    outcome = result_outcome(result)
    row["outcome"] = outcome.value if outcome is not None else None
    row["success"] = bool(result["success"]) if "success" in result else pd.NA
    row["reason"] = str(result.get("reason", ""))
    for key in _RESULT_COLUMNS[2:]:
        row[key] = _number(result.get(key))
    distance = result.get("distance_m") or {}
    for label in WALKABLE_CLASSES:
        row[f"{label}_m"] = _number(distance.get(label)) if result else math.nan
    constrained = result_constrained_classes(result)
    row["constrained_classes"] = ",".join(constrained)
    row["violation_m"] = (
        sum(_number(distance.get(label)) for label in constrained) if result else math.nan
    )
    row["n_steps"] = len(log.steps)
    row.update(_waiting_columns(log.steps))
    row.update(_escape_columns(log.steps))
    row["complete"] = log.complete
    row["incomplete_reason"] = log.incomplete_reason
    for key in VERSION_KEYS:
        row[key] = meta.get(key, "")
    row["file"] = str(log.file)
    for key, value in result.items():  # result keys a newer runner added: keep them
        if key not in row and key not in ("distance_m", "t_s") and _is_scalar(value):
            row[key] = value
    return row


# --- what older logs say in other words -------------------------------------------------------
# Logs from before the episode result named its outcome say it only in the reason's text,
# which began with one of these.
_OUTCOME_OF_OLD_REASON = (
    ("goal reached", Outcome.GOAL_REACHED),
    ("time limit", Outcome.TIME_LIMIT),
    ("collision", Outcome.COLLISION),
    ("no_plan", Outcome.NO_PLAN),
    ("violated", Outcome.TASK_VIOLATED),
)
# Logs from before the result named its task's constrained classes: the analysis then took
# every task for the sidewalks-only one (the task of every shipped scenario until then).
_OLD_CONSTRAINED_CLASSES = ("road", "crosswalk", "grass")


def result_outcome(result: Mapping) -> Outcome | None:
    """How the episode of a result ended; None without a result, or for an outcome this
    rcr-sumo does not know (a newer one's) or an old reason it cannot tell."""
    if "outcome" in result:
        try:
            return Outcome(result["outcome"])
        except ValueError:
            return None
    text = str(result.get("reason", "")).strip().lower()
    return next((o for prefix, o in _OUTCOME_OF_OLD_REASON if text.startswith(prefix)), None)


def result_constrained_classes(result: Mapping) -> tuple[str, ...]:
    """The classes the episode's task forbade, whose metres are its violations."""
    if not result:
        return ()
    classes = result.get("constrained_classes")
    return _OLD_CONSTRAINED_CLASSES if classes is None else tuple(map(str, classes))


WAITING_PREFIX = "waiting_"  # waiting_<reason>_s: the seconds held for one reason


def waiting_column(reason: str) -> str:
    """The episode column of the seconds held at kerbs for ``reason`` ("red signal" ->
    ``waiting_red_signal_s``)."""
    slug = "_".join("".join(c if c.isalnum() else " " for c in reason.lower()).split())
    return f"{WAITING_PREFIX}{slug or 'unnamed'}_s"


def _waiting_columns(steps: list[dict]) -> dict[str, float]:
    """Simulated seconds the agent held at a kerb (steps with a ``waiting`` reason), in all
    (``waiting_s``) and per reason (:func:`waiting_column`). ``waiting_s`` is NaN and there
    are no reasons for logs older than that field, or too short to tell the step length."""
    if len(steps) < 2 or "waiting" not in steps[0]:
        return {"waiting_s": math.nan}
    step_s = float(np.median(np.diff([step["t_s"] for step in steps])))
    counts = Counter(str(step["waiting"]) for step in steps if step.get("waiting"))
    columns = {"waiting_s": step_s * sum(counts.values())}
    columns.update({waiting_column(reason): step_s * n for reason, n in counts.items()})
    return columns


def _escape_columns(steps: list[dict]) -> dict[str, float]:
    """How often the agent, on a crossing, escaped a vehicle that might not stop
    (``escapes``: the runs of steps with an ``escape``; ``escapes_back``: of those, the ones
    that began stepping back); NaN for logs older than that field."""
    if not steps or "escape" not in steps[0]:
        return {"escapes": math.nan, "escapes_back": math.nan}
    moves = [str(step.get("escape", "")) for step in steps]
    starts = [m for i, m in enumerate(moves) if m and (i == 0 or not moves[i - 1])]
    return {"escapes": float(len(starts)), "escapes_back": float(starts.count("step back"))}


def _is_scalar(value) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _step_frame(log: EpisodeLog) -> pd.DataFrame:
    frame = pd.DataFrame.from_records(log.steps, columns=STEP_COLUMNS[1:])
    frame.insert(0, "episode_id", log.episode_id)
    return frame


def _relaxation_rows(log: EpisodeLog) -> tuple[list[dict], list[dict]]:
    decisions, candidates = [], []
    for decision in log.relaxations:
        chosen = next((c for c in decision.get("candidates", []) if c.get("chosen")), {})
        decisions.append(
            {
                "episode_id": log.episode_id,
                "t_s": decision.get("t_s"),
                "method": decision.get("method"),
                "region": decision.get("chosen_region"),
                "label": chosen.get("label"),
                "s_d": _number(chosen.get("s_d")),
                "s_c": _number(chosen.get("s_c")),
                "s_s": _number(chosen.get("s_s")),
                "n_candidates": len(decision.get("candidates", [])),
                "d_robot_m": _number(decision.get("d_robot_m")),
                "d_min_m": _number(decision.get("d_min_m")),
            }
        )
        for candidate in decision.get("candidates", []):
            centre = candidate.get("centre_xy_m") or (math.nan, math.nan)
            candidates.append(
                {
                    "episode_id": log.episode_id,
                    "t_s": decision.get("t_s"),
                    "region": candidate.get("region"),
                    "label": candidate.get("label"),
                    "centre_x_m": _number(centre[0]),
                    "centre_y_m": _number(centre[1]),
                    "s_d": _number(candidate.get("s_d")),
                    "s_c": _number(candidate.get("s_c")),
                    "s_s": _number(candidate.get("s_s")),
                    "chosen": bool(candidate.get("chosen")),
                }
            )
    return decisions, candidates


def _task_rows(log: EpisodeLog) -> list[dict]:
    return [
        {
            "episode_id": log.episode_id,
            "t_s": t.get("t_s"),
            "formula": t.get("formula"),
            "reason": t.get("reason"),
        }
        for t in log.tasks
    ]


def _plan_rows(log: EpisodeLog) -> list[dict]:
    return [
        {
            "episode_id": log.episode_id,
            "t_s": p.get("t_s"),
            "regions": " ".join(p.get("regions", [])),
            "n_regions": len(p.get("regions", [])),
            "cost_m": _number(p.get("cost_m")),
            "reason": p.get("reason"),
        }
        for p in log.plans
    ]


# --- checks across logs ---------------------------------------------------------------------
def _version_problems(logs: list[EpisodeLog]) -> list[str]:
    """One line per version key whose value differs between logs, naming the odd files."""
    problems = []
    for key in VERSION_KEYS:
        groups: dict[str, list[Path]] = defaultdict(list)
        for log in logs:
            groups[log.episode.get(key, "") or "(none)"].append(log.file)
        if len(groups) < 2:
            continue
        ordered = sorted(groups.items(), key=lambda item: -len(item[1]))
        parts = [f"{value} ({len(files)} logs)" for value, files in ordered]
        odd = [str(f) for _, files in ordered[1:] for f in files]
        named = ", ".join(odd[:_MAX_NAMED_FILES]) + (" ..." if len(odd) > _MAX_NAMED_FILES else "")
        problems.append(
            f"logs mix {key.replace('_', ' ')}s: {', '.join(parts)}; "
            f"compare with care; the less common: {named}"
        )
    return problems


def _deduplicate(logs: list[EpisodeLog]) -> tuple[list[EpisodeLog], list[str]]:
    """Keep one log per episode (map, method, seed, id): the complete one, else the first."""
    kept: dict[tuple, EpisodeLog] = {}
    problems = []
    for log in logs:
        meta = log.episode
        key = (meta.get("map"), meta.get("method"), meta.get("seed"), log.episode_id)
        previous = kept.get(key)
        if previous is None:
            kept[key] = log
            continue
        keep, drop = (log, previous) if log.complete and not previous.complete else (previous, log)
        kept[key] = keep
        problems.append(
            f"{drop.file}: duplicate of episode {log.episode_id!r} in {keep.file}; "
            "this file is left out"
        )
    return list(kept.values()), problems


# --- the entry point ------------------------------------------------------------------------
def _frame(rows: list[dict], columns: tuple[str, ...]) -> pd.DataFrame:
    return pd.DataFrame.from_records(rows, columns=columns)


def load_logs(paths_or_folders: Iterable[str | Path] | str | Path, *, steps: bool = True) -> LogSet:
    """Read episode logs (files and/or folders) into a :class:`LogSet`.

    ``steps=False`` leaves the per-step table empty, to save memory on big sets (the
    files are read either way).
    """
    files, problems = find_logs(paths_or_folders)
    logs = []
    for path in files:
        try:
            log = read_episode_log(path)
        except RecordingError as error:
            crash = read_crash_note(path)
            problems.append(f"{error}; {crashed_because(crash)}" if crash else str(error))
            continue
        if not log.complete:
            problems.append(f"{path}: incomplete log: {log.incomplete_reason}")
        logs.append(log)
    if not logs:
        detail = "; ".join(problems) if problems else "no paths given"
        raise RecordingError(f"no readable episode logs: {detail}")
    logs, duplicates = _deduplicate(logs)
    problems.extend(duplicates)
    problems.extend(_version_problems(logs))
    return _log_set(logs, problems, with_steps=steps)


def _log_set(logs: list[EpisodeLog], problems: list[str], *, with_steps: bool) -> LogSet:
    decisions, candidates, tasks, plans = [], [], [], []
    for log in logs:
        log_decisions, log_candidates = _relaxation_rows(log)
        decisions += log_decisions
        candidates += log_candidates
        tasks += _task_rows(log)
        plans += _plan_rows(log)
    step_frames = [_step_frame(log) for log in logs if with_steps and log.steps]
    steps = (
        pd.concat(step_frames, ignore_index=True)
        if step_frames
        else pd.DataFrame(columns=STEP_COLUMNS)
    )
    episodes = pd.DataFrame.from_records([_episode_row(log) for log in logs])
    episodes["success"] = episodes["success"].astype("boolean")
    episodes["complete"] = episodes["complete"].astype(bool)
    return LogSet(
        episodes=episodes,
        steps=steps,
        relaxations=_frame(decisions, RELAXATION_COLUMNS),
        candidates=_frame(candidates, CANDIDATE_COLUMNS),
        tasks=_frame(tasks, TASK_COLUMNS),
        plans=_frame(plans, PLAN_COLUMNS),
        problems=tuple(problems),
    )
