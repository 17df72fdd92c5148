"""The episode recorder: one MCAP file per episode, JSON messages in simulation time.

A log is *complete* only when it holds the episode-result message, not merely when it is
closed. So a run that raised (the recorder is a context manager: it logs the exception,
closes and renames) yields a closed log without a result, and a hard crash leaves a
truncated ``.partial``; the reader reads both as far as they go and marks them incomplete.
The file itself (its crash safety, flushing, metadata) is :class:`LogFile`'s; the display
messages are built in :mod:`rcr_sumo.recording.foxglove`; what a step and an outcome are,
in :mod:`rcr_sumo.recording.records`.

Cost: the per-step calls (:meth:`EpisodeRecorder.pose`, :meth:`~EpisodeRecorder.step`,
:meth:`~EpisodeRecorder.vehicles`) build a small dict and JSON-encode it with one
pre-built encoder; compression happens once per chunk.
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rcr_sumo.errors import RecordingError
from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES, SemanticMap
from rcr_sumo.recording import foxglove as F
from rcr_sumo.recording import schemas as S
from rcr_sumo.recording.log_file import PARTIAL_SUFFIX, LogFile, metadata_records
from rcr_sumo.recording.records import Outcome, StepRecord

__all__ = ["EPISODE_KEYS", "PARTIAL_SUFFIX", "RESULT_KEYS", "EpisodeRecorder"]

EPISODE_KEYS = ("episode_id", "map", "method", "seed")
# What an episode result must hold: what its schema requires (the time is the recorder's).
RESULT_KEYS = tuple(key for key in S.schema_of(S.RESULT)["required"] if key != "t_s")
CANDIDATE_KEYS = ("region", "label", "centre_xy_m", "s_d", "s_c", "s_s", "chosen")


class EpisodeRecorder:
    """Writes one episode to ``path`` (``.mcap`` is appended if missing). See module doc.

    ``scenario`` is the scenario's content (e.g. the parsed TOML); its format version
    (:func:`~rcr_sumo.recording.log_file.scenario_format`) is copied to the episode
    metadata. ``episode`` must hold ``episode_id``, ``map``, ``method`` and ``seed``;
    further keys are kept.
    """

    def __init__(
        self,
        path: str | Path,
        scenario: Mapping,
        episode: Mapping,
        *,
        chunk_size_bytes: int = 256 * 1024,
        compression: str = "zstd",
        flush_interval_s: float = 5.0,
        map_min_interval_s: float = 5.0,
        frame_transforms: bool = True,
    ) -> None:
        _require(episode, EPISODE_KEYS, "the episode description")
        path = Path(path)
        path = path if path.suffix == ".mcap" else path.with_name(path.name + ".mcap")
        self._frame_transforms = frame_transforms
        self._maps = _MapThrottle(map_min_interval_s)
        self._has_result = False
        self._file = LogFile(
            path,
            metadata_records(scenario, episode),
            chunk_size_bytes=chunk_size_bytes,
            compression=compression,
            flush_interval_s=flush_interval_s,
        )

    @property
    def path(self) -> Path:
        return self._file.path

    @property
    def partial_path(self) -> Path:
        return self._file.partial_path

    # --- the agent ------------------------------------------------------------------------
    def pose(self, t_s: float, x_m: float, y_m: float, yaw_rad: float) -> None:
        """The agent's pose (foxglove.PoseInFrame) and, if enabled, the world->agent frame."""
        ns = F.time_ns(t_s)
        self._file.write(S.POSE, ns, F.pose_in_frame(ns, x_m, y_m, yaw_rad))
        if self._frame_transforms:
            self._file.write(S.TF, ns, F.frame_transform(ns, x_m, y_m, yaw_rad))

    def step(self, record: StepRecord) -> None:
        """One control step (rcr_sumo.Step), at its time ``record.t_s``; its label may be a
        :class:`~rcr_sumo.maps.semantic_map.Label`."""
        message = record._asdict()
        message["label"] = F.label_key(record.label)
        if record.nearest_vehicle_m is not None:
            message["nearest_vehicle_m"] = float(record.nearest_vehicle_m)
        message["waiting"] = str(record.waiting)
        message["escape"] = str(record.escape)
        self._file.write(S.STEP, F.time_ns(record.t_s), message)

    def vehicles(self, t_s: float, vehicles: Iterable[Any]) -> None:
        """The vehicles now around (one cube each); replaces the previous set."""
        ns = F.time_ns(t_s)
        self._file.write(S.VEHICLES, ns, F.vehicles_scene(ns, vehicles))

    # --- the task and its plan ------------------------------------------------------------
    def plan(
        self, t_s: float, regions: Sequence[str], cost_m: float | None, path_xy_m: Any, reason: str
    ) -> None:
        """A plan change: the region sequence (rcr_sumo.PlanChange) and the path as a line."""
        ns = F.time_ns(t_s)
        cost = None if cost_m is None or not math.isfinite(cost_m) else float(cost_m)
        self._file.write(
            S.PLAN,
            ns,
            {"t_s": t_s, "regions": [str(r) for r in regions], "cost_m": cost, "reason": reason},
        )
        self._file.write(S.PATH, ns, F.path_scene(ns, path_xy_m))

    def task(self, t_s: float, formula_text: str, reason: str) -> None:
        """The LTL task now in force (rcr_sumo.Task), and why it changed."""
        ns = F.time_ns(t_s)
        self._file.write(S.TASK, ns, {"t_s": t_s, "formula": formula_text, "reason": reason})

    def relaxation(self, t_s: float, decision: Mapping) -> None:
        """A relaxation decision (rcr_sumo.RelaxationDecision) with every candidate's scores.

        ``decision``: ``method``, ``chosen_region`` (None if nothing was relaxed) and
        ``candidates``, each with ``region``, ``label``, ``centre_xy_m``, ``s_d``, ``s_c``,
        ``s_s`` (None where the method has no such score) and ``chosen``; optionally the
        trigger's ``d_robot_m`` and ``d_min_m``.
        """
        message = relaxation_message(t_s, decision)
        self._file.write(S.RELAXATION, F.time_ns(t_s), message)
        self.log(
            t_s,
            "info",
            f"relaxation ({message['method']}): chose {message['chosen_region']} among "
            f"{len(message['candidates'])} candidates",
        )

    def relaxed_regions(self, t_s: float, regions: Iterable[Mapping]) -> None:
        """All regions relaxed so far; each a mapping with ``region``, ``label`` and
        ``cells_xy_m`` (cell centres, with ``cell_size_m``) and/or ``polygon_xy_m``."""
        ns = F.time_ns(t_s)
        self._file.write(S.RELAXED, ns, F.relaxed_scene(ns, regions))

    # --- the map, log lines, the result -----------------------------------------------------
    def semantic_map(self, t_s: float, semantic_map: SemanticMap, *, force: bool = False) -> bool:
        """The (agent's) semantic map as a foxglove.Grid; True if written now.

        An unchanged map is skipped; a changed one is written at most every
        ``map_min_interval_s`` (the newest held back is written on close), because a big
        map is megabytes of JSON.
        """
        if not self._maps.due(t_s, semantic_map, force):
            return False
        self._write_map(t_s, semantic_map)
        return True

    def _write_map(self, t_s: float, semantic_map: SemanticMap) -> None:
        ns = F.time_ns(t_s)
        self._file.write(S.SEMANTIC_MAP, ns, F.grid_message(ns, semantic_map))
        self._maps.written(t_s, semantic_map)

    def log(
        self,
        t_s: float,
        level: str | int,
        message: str,
        *,
        name: str = "rcr_sumo",
        file: str = "",
        line: int = 0,
    ) -> None:
        """A log line (foxglove.Log); ``level`` is a name (``"info"``) or Foxglove's number."""
        ns = F.time_ns(t_s)
        self._file.write(S.LOG, ns, F.log_line(ns, level, message, name, file, line))

    def result(self, t_s: float, result: Mapping) -> None:
        """The episode result (rcr_sumo.EpisodeResult): what makes the log complete.

        Required keys (:data:`RESULT_KEYS`): ``outcome`` (an :class:`Outcome` or its
        value), ``success``, ``reason``, ``time_s``, ``path_length_m``, ``distance_m`` (a
        mapping with every walkable class, ``road``, ``crosswalk``, ``grass``,
        ``sidewalk``, in m), ``relaxations``, ``collisions``, ``near_misses``,
        ``min_vehicle_distance_m`` (None if no vehicle was seen) and
        ``constrained_classes`` (the classes the task forbids). Further keys are kept and
        show up as columns when the logs are loaded.
        """
        if self._has_result:
            raise RecordingError(f"log {self.path} already has an episode result")
        ns = F.time_ns(t_s)
        self._file.write(S.RESULT, ns, result_message(t_s, result))
        self._has_result = True

    # --- closing --------------------------------------------------------------------------
    @property
    def has_result(self) -> bool:
        return self._has_result

    def close(self) -> Path:
        """Write any held-back map, the summary and footer; rename to the final name."""
        if not self._file.closed:
            pending = self._maps.pending
            if pending is not None:
                self._write_map(*pending)
        return self._file.close()

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is not None and not self._file.closed:
            # The episode died: say why in the log itself, then close it (without a result,
            # so the reader marks it incomplete).
            where = traceback.extract_tb(tb)[-1] if tb is not None else None
            self.log(
                self._file.last_ns / 1e9,
                "fatal",
                f"episode aborted: {exc_type.__name__}: {exc}",
                file=where.filename if where else "",
                line=(where.lineno or 0) if where else 0,
            )
        self.close()


class _MapThrottle:
    """Which semantic maps to write: changed ones, at most every ``min_interval_s``; the
    newest held back is :attr:`pending`, for the recorder to write on close."""

    def __init__(self, min_interval_s: float) -> None:
        self._min_interval_s = min_interval_s
        self._last_s: float | None = None
        self._last_labels: np.ndarray | None = None
        self.pending: tuple[float, SemanticMap] | None = None

    def due(self, t_s: float, semantic_map: SemanticMap, force: bool) -> bool:
        last = self._last_labels
        if (
            last is not None
            and last.shape == semantic_map.labels.shape
            and np.array_equal(last, semantic_map.labels)
        ):
            return False
        if force or self._last_s is None or t_s - self._last_s >= self._min_interval_s:
            return True
        self.pending = (t_s, semantic_map)
        return False

    def written(self, t_s: float, semantic_map: SemanticMap) -> None:
        self._last_s = t_s
        self._last_labels = semantic_map.labels
        self.pending = None


# --- the project's messages -----------------------------------------------------------------
def relaxation_message(t_s: float, decision: Mapping) -> dict:
    """An rcr_sumo.RelaxationDecision from a decision record (see
    :meth:`EpisodeRecorder.relaxation`)."""
    _require(decision, ("method", "chosen_region", "candidates"), "a relaxation decision")
    candidates = []
    for candidate in decision["candidates"]:
        _require(candidate, CANDIDATE_KEYS, "a relaxation candidate")
        candidates.append(
            {
                "region": str(candidate["region"]),
                "label": F.label_key(candidate["label"]),
                "centre_xy_m": [float(v) for v in candidate["centre_xy_m"]],
                "s_d": _optional_float(candidate["s_d"]),
                "s_c": _optional_float(candidate["s_c"]),
                "s_s": _optional_float(candidate["s_s"]),
                "chosen": bool(candidate["chosen"]),
            }
        )
    chosen = decision["chosen_region"]
    return {
        "t_s": t_s,
        "method": str(decision["method"]),
        "chosen_region": None if chosen is None else str(chosen),
        "d_robot_m": _optional_float(decision.get("d_robot_m")),
        "d_min_m": _optional_float(decision.get("d_min_m")),
        "candidates": candidates,
    }


def result_message(t_s: float, result: Mapping) -> dict:
    """An rcr_sumo.EpisodeResult from a result record (see :meth:`EpisodeRecorder.result`)."""
    _require(result, RESULT_KEYS, "the episode result")
    _require(result["distance_m"], WALKABLE_CLASSES, "the episode result's distance_m")
    try:
        outcome = Outcome(result["outcome"])
    except ValueError:
        known = ", ".join(repr(o.value) for o in Outcome)
        raise RecordingError(
            f"the episode result's outcome {result['outcome']!r} is none of {known}"
        ) from None
    return {
        **result,
        "outcome": outcome.value,
        "constrained_classes": [str(c) for c in result["constrained_classes"]],
        "t_s": t_s,
        "min_vehicle_distance_m": _optional_float(result["min_vehicle_distance_m"]),
    }


def _require(values: Mapping, keys: Iterable[str], what: str) -> None:
    missing = [key for key in keys if key not in values]
    if missing:
        raise RecordingError(f"{what} lacks {', '.join(missing)}")


def _optional_float(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None
