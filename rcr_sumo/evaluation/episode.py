"""One navigation episode in SUMO traffic: scenario in, result (and a log) out.

:func:`run_episode` runs in the calling process; :func:`run_episode_isolated` runs it in a
worker process of its own, so that a crash inside SUMO (libsumo segfaults take the whole
process with them) becomes a failed episode with its reason instead of a dead batch.

An episode ends when the goal is reached, a vehicle hits the agent, planning finds no way
(the task cannot be satisfied even after relaxing), or the scenario's time limit passes.
What the agent walked is measured on the ground-truth map: metres per label (road,
crosswalk, grass, sidewalk), plus the safety record from the agent's own footprint check
every step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rcr_sumo import __version__
from rcr_sumo.caches import cache_root
from rcr_sumo.errors import RcrError
from rcr_sumo.evaluation.gui_view import GuiView
from rcr_sumo.evaluation.outcome import EpisodeOutcome, episode_id
from rcr_sumo.ltl import parse
from rcr_sumo.maps.area import AREA_EDGE_M, area_text, at_open_edge
from rcr_sumo.maps.nets import NetFiles, read_credit
from rcr_sumo.maps.rasterise import cache_path, source_digest
from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES, Label, SemanticMap
from rcr_sumo.navigator import NavigationStatus, Navigator, StepReport
from rcr_sumo.recording.crash_note import write_crash_note
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from rcr_sumo.recording.records import Outcome, StepRecord
from rcr_sumo.regions.growing import split_instances
from rcr_sumo.relaxation.policies import RelaxationPolicy, constrained_classes
from rcr_sumo.scenario import VEHICLES_LOGGED_RANGE_M, Scenario, effective_config, load_scenario
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.gui import GuiSettings
from rcr_sumo.sim.sumo.traffic import TrafficFiles, random_traffic
from rcr_sumo.sim.sumo.world import SumoWorld
from rcr_sumo.sim.worker import DEFAULT_TIMEOUT_S, WorkerResult, run_in_worker

VEHICLES_EVERY_STEPS = 2  # vehicles are logged at half the step rate: most of a log's bytes


@dataclass(frozen=True)
class EpisodeRequest:
    """Which episode to run: a scenario file, the episode number, optional overrides."""

    scenario_path: str
    episode: int = 0
    output_dir: str | None = None  # default: the scenario's output folder
    cache_dir: str | None = None  # default: rcr_sumo.caches.cache_root()'s choice
    method: str | None = None  # default: the scenario's relaxation method
    record: bool = True
    picture: bool = True
    # (speed [m/s], yaw rate [rad/s]) per step: drive the agent with these instead of the
    # navigator, which is not built (the benchmark's floor: SUMO, moving the person, the
    # safety check and the log, with no sensing or planning). Same scenario and commands:
    # the same trajectory and the same traffic as the episode they came from. The replay
    # checks no goal: it stands still after the last command until the scenario's time
    # limit (give it a limit of the episode's own time to stop where the episode did).
    replay_commands: tuple[tuple[float, float], ...] | None = None
    # the scenario itself, when it was built or changed in code (the Python API's): run as
    # it is, and scenario_path is only its name; None: read from scenario_path
    scenario: Scenario | None = None
    # run the episode in sumo-gui, drawn as it goes (rcr_sumo.evaluation.gui_view); the
    # same episode, step for step
    gui: GuiSettings | None = None


ProgressCallback = Callable[[float, float, int, str], None]  # time_s, to_goal_m, relaxations


def cached_instances(
    net_files: NetFiles, semantic: SemanticMap, cache_dir: str | Path | None = None
) -> SemanticMap:
    """``split_instances`` of the net's map, cached beside its raster (seconds on a town)."""
    digest = source_digest(net_files)
    area = semantic.metadata.get("area_m")  # an area's instances are cached per area
    tag = "" if area is None else "-area-" + "_".join(f"{v:.0f}" for v in area)
    kind = f"instances-{semantic.resolution_m:g}m{tag}.npz"
    path = cache_path(net_files, kind, cache_dir, digest)
    if path.is_file():
        try:
            cached = SemanticMap.load(path)
            if cached.metadata.get("source_digest") == digest and cached.shape == semantic.shape:
                return cached
        except RcrError:
            pass  # stale or unreadable: split again
    instances = split_instances(semantic)
    instances = replace(instances, metadata={**instances.metadata, "source_digest": digest})
    instances.save(path)
    return instances


def _output_dir(request: EpisodeRequest, scenario: Scenario) -> Path:
    return Path(request.output_dir) if request.output_dir else scenario.output_dir


def _scenario_or_none(request: EpisodeRequest) -> Scenario | None:
    """The request's scenario; None if it does not load (then no episode starts either)."""
    try:
        return _request_scenario(request)
    except RcrError:
        return None


def _request_scenario(request: EpisodeRequest) -> Scenario:
    return request.scenario or load_scenario(request.scenario_path)


def planned_log_path(request: EpisodeRequest, scenario: Scenario | None = None) -> Path | None:
    """Where :func:`run_episode` writes the request's log (``scenario``: the request's, if
    loaded already); None if it records none or its scenario does not load."""
    scenario = scenario or _scenario_or_none(request)
    if not request.record or scenario is None:
        return None
    ident = episode_id(scenario.name, request.method or scenario.relaxation.method, request.episode)
    return _output_dir(request, scenario) / f"{ident}.mcap"


def crashed_outcome(
    request: EpisodeRequest, reason: str, *, wall_s: float = 0.0, scenario: Scenario | None = None
) -> EpisodeOutcome:
    """The failed episode of a request whose worker died (or whose task a cluster lost),
    named as its log is named: by its scenario's name (``scenario``: the request's, if
    loaded already), or by the scenario file's name where that does not load."""
    scenario = scenario or _scenario_or_none(request)
    if scenario is None:
        name, map_name, method, seed = Path(request.scenario_path).stem, "?", request.method, -1
    else:
        name, map_name, method, seed = (
            scenario.name,
            scenario.net.name,
            request.method or scenario.relaxation.method,
            scenario.seed,
        )
    method = method or "?"
    return EpisodeOutcome(
        episode_id=episode_id(name, method, request.episode),
        scenario=name,
        map=map_name,
        method=method,
        episode=request.episode,
        seed=seed,
        outcome=Outcome.CRASHED,
        reason=reason,
        wall_s=wall_s,
    )


def prepare_traffic(scenario: Scenario, cache_dir: Path) -> TrafficFiles:
    """The scenario's traffic files; random traffic is generated once into ``cache_dir``."""
    if scenario.traffic.random is not None:
        return random_traffic(scenario.net.net_path, cache_dir, scenario.traffic.random)
    return scenario.traffic.files or TrafficFiles()


def run_episode(
    request: EpisodeRequest, progress: ProgressCallback | None = None
) -> EpisodeOutcome:
    """Run one episode here, in this process (see :func:`run_episode_isolated`)."""
    started = time.perf_counter()
    scenario = _request_scenario(request).overridden(request.method)
    method = scenario.relaxation.method
    relaxation = scenario.relaxation
    output_dir = _output_dir(request, scenario)
    output_dir.mkdir(parents=True, exist_ok=True)
    ident = episode_id(scenario.name, method, request.episode)
    cache_dir = cache_root(request.cache_dir)

    # a small town's whole map, or (a big town) the map of the area around start and goal
    semantic, start_xy, goal_xy = scenario.episode_map(
        scenario.town_map(cache_dir), request.episode
    )
    instances = cached_instances(scenario.net, semantic, cache_dir)
    traffic = prepare_traffic(scenario, cache_dir)
    config, sumo = scenario.navigator, scenario.sumo
    # the policy's trial plans are planned as the navigator plans (its robot, its prices)
    policy = RelaxationPolicy(
        relaxation, parse(scenario.task), max(semantic.size_m), config.cost_map
    )
    start = Pose(*start_xy, math.atan2(goal_xy[1] - start_xy[1], goal_xy[0] - start_xy[0]))
    meta = {
        "episode_id": ident,
        "map": scenario.net.name,
        "method": method,
        "seed": scenario.seed,
        "episode": request.episode,
        "scenario": scenario.name,
        "start_xy_m": list(start_xy),
        "goal_xy_m": list(goal_xy),
    }
    log_path = output_dir / f"{ident}.mcap" if request.record else None
    base = EpisodeOutcome(
        ident,
        scenario.name,
        scenario.net.name,
        method,
        request.episode,
        scenario.seed,
        Outcome.TIME_LIMIT,
        "",
        constrained_classes=constrained_classes(policy.original_task),
        start_xy_m=start_xy,
        goal_xy_m=goal_xy,
    )
    scenario_meta = _scenario_metadata(scenario.overridden(output_dir=output_dir))
    recorder = EpisodeRecorder(log_path, scenario_meta, meta) if log_path else None
    try:
        with SumoWorld(
            scenario.net.net_path, traffic, semantic, start, sumo, cache_dir=cache_dir,
            gui=request.gui, outputs_prefix=output_dir / ident,
        ) as world:
            if request.replay_commands is None:
                navigator = Navigator(
                    world, policy.initial_task(), goal_xy, config, policy,
                    ground_instances=instances,
                )
            else:
                navigator = CommandReplay(world, policy.initial_task(), request.replay_commands)
            loop = _EpisodeLoop(
                world, navigator, policy, semantic, recorder, goal_xy, scenario.safety
            )
            outcome = loop.run(scenario.time_limit_s, progress)
        outcome = replace(
            base,
            **outcome,
            wall_s=time.perf_counter() - started,
            log_path=str(log_path) if log_path else None,
        )
        if recorder is not None:
            recorder.result(outcome.time_s, outcome.log_record())
    finally:
        if recorder is not None:
            recorder.close()
    if request.picture:
        from rcr_sumo.evaluation.picture import draw_episode

        picture = output_dir / f"{ident}.png"
        draw_episode(
            semantic,
            loop.trace_xy_m,
            loop.relaxed_cells_xy_m(),
            loop.close_calls_xy_m,
            start_xy,
            goal_xy,
            picture,
            title=f"{ident}: {outcome.reason}",
            credit=read_credit(scenario.net.folder),
        )
        outcome = replace(outcome, picture_path=str(picture))
    return outcome


def _scenario_metadata(scenario: Scenario) -> dict:
    return {
        "format": 1,
        "name": scenario.name,
        "file": str(scenario.path),
        "rcr_sumo_version": __version__,
        "content": dict(scenario.raw),
        "config": effective_config(scenario),  # every value the episode used
    }


class CommandReplay:
    """Stands in for the navigator: applies recorded commands, one per step, and nothing else.

    After the last command it asks for zero speed and yaw rate.
    """

    task_plan = None
    global_path = None
    region_map = None

    def __init__(self, world, task, commands: Sequence[tuple[float, float]]):
        self.world, self.task = world, task
        self._commands = [(float(v), float(w)) for v, w in commands]
        self._next = 0

    def step(self) -> StepReport:
        index = self._next
        self._next += 1
        speed_mps, yaw_rate_radps = (
            self._commands[index] if index < len(self._commands) else (0.0, 0.0)
        )
        self.world.apply_command(speed_mps, yaw_rate_radps)
        self.world.step()
        return StepReport(
            self.world.time_s, NavigationStatus.RUNNING, speed_mps, yaw_rate_radps, False, None
        )


# The navigator's verdicts that end an episode without reaching the goal.
_OUTCOME_OF_STATUS = {
    NavigationStatus.NO_PLAN: Outcome.NO_PLAN,
    NavigationStatus.VIOLATED: Outcome.TASK_VIOLATED,
}


class _EpisodeLoop:
    """Steps the navigator in the world and keeps the episode's books."""

    def __init__(self, world, navigator, policy, semantic, recorder, goal_xy, safety):
        self.world, self.navigator, self.policy = world, navigator, policy
        self.semantic, self.recorder, self.goal_xy = semantic, recorder, goal_xy
        self.distance_m = dict.fromkeys(WALKABLE_CLASSES, 0.0)
        self.trace_xy_m: list[tuple[float, float]] = []
        self.close_calls_xy_m: list[tuple[float, float]] = []
        self.collisions = 0
        self.near_misses = 0
        self.min_vehicle_distance_m = math.inf
        self._near_ids: set[str] = set()
        self._decisions_logged = 0
        self._task_logged = None
        self.near_miss_margin_m = safety.near_miss_margin_m
        overlay = getattr(world, "overlay", None)  # sumo-gui's drawing, if it runs in one
        constrained = constrained_classes(policy.original_task)
        self.view = None if overlay is None else GuiView(overlay, constrained)
        # a big town's episode maps only its area (rcr_sumo.maps.area); None: the whole town
        self.area_m = semantic.metadata.get("area_m")
        self.town_m = semantic.metadata.get("town_m")

    def run(self, time_limit_s: float, progress: ProgressCallback | None) -> dict:
        world, navigator = self.world, self.navigator
        dt_s = world.dt_s
        max_steps = int(math.ceil(time_limit_s / dt_s))
        pose = world.agent_pose()
        self.trace_xy_m.append((pose.x_m, pose.y_m))
        if self.recorder is not None:
            self.recorder.semantic_map(0.0, self.semantic)
        outcome, reason, steps = Outcome.TIME_LIMIT, f"time limit {time_limit_s:g} s", max_steps
        next_progress_s = 0.0
        loop_started, loop_started_cpu = time.perf_counter(), time.process_time()
        for step in range(max_steps):
            report = navigator.step()
            pose = world.agent_pose()
            self._account(pose, step, report)
            if self.view is not None:
                self.view.update(step, world.time_s, navigator, tuple(self.policy.relaxed), pose)
            if report.status is NavigationStatus.REACHED:
                outcome, reason, steps = Outcome.GOAL_REACHED, "goal reached", step + 1
                break
            if report.status in _OUTCOME_OF_STATUS:
                outcome, steps = _OUTCOME_OF_STATUS[report.status], step + 1
                reason = f"{report.status.value}: {report.reason}"
                if self.area_m is not None:
                    reason += f" (within the episode's area, {area_text(self.area_m)})"
                break
            if self._leaving_area(pose):
                outcome, steps = Outcome.NO_PLAN, step + 1
                reason = (
                    f"left its area: the agent reached the edge of the episode's area "
                    f"({area_text(self.area_m)}), beyond which nothing is mapped; "
                    "widen [area] margin_factor or min_margin_m"
                )
                break
            if self.collisions:
                outcome, reason, steps = Outcome.COLLISION, "collision with a vehicle", step + 1
                break
            if progress is not None and world.time_s >= next_progress_s:
                progress(world.time_s, self._to_goal_m(pose), len(self.policy.decisions), "")
                next_progress_s += 1.0
        loop_wall_s = time.perf_counter() - loop_started
        loop_cpu_s = time.process_time() - loop_started_cpu
        if progress is not None:
            progress(world.time_s, self._to_goal_m(pose), len(self.policy.decisions), reason)
        return {
            "loop_wall_s": loop_wall_s,
            "loop_cpu_s": loop_cpu_s,
            "sumo_step_wall_s": world.step_timings_s["sumo_step"],
            "outcome": outcome,
            "reason": reason,
            "time_s": world.time_s,
            "steps": steps,
            "path_length_m": sum(self.distance_m.values()),
            "distance_m": dict(self.distance_m),
            "relaxations": len(self.policy.decisions),
            "relaxed_regions": tuple(self.policy.relaxed),
            "collisions": self.collisions,
            "near_misses": self.near_misses,
            "min_vehicle_distance_m": None
            if math.isinf(self.min_vehicle_distance_m)
            else self.min_vehicle_distance_m,
        }

    def _leaving_area(self, pose) -> bool:
        if self.area_m is None or self.town_m is None:
            return False
        return at_open_edge(pose.x_m, pose.y_m, self.area_m, self.town_m, AREA_EDGE_M)

    def _to_goal_m(self, pose) -> float:
        return math.hypot(pose.x_m - self.goal_xy[0], pose.y_m - self.goal_xy[1])

    def _account(self, pose, step: int, report) -> None:
        last = self.trace_xy_m[-1]
        moved_m = math.hypot(pose.x_m - last[0], pose.y_m - last[1])
        label = Label(int(self.semantic.label_at(pose.x_m, pose.y_m)))
        if label.key in self.distance_m:
            self.distance_m[label.key] += moved_m
        self.trace_xy_m.append((pose.x_m, pose.y_m))
        safety = self.world.safety_report(self.near_miss_margin_m)
        self.min_vehicle_distance_m = min(self.min_vehicle_distance_m, safety.min_clearance_m)
        if safety.collision:
            self.collisions += len(safety.collision_ids)
        new_near = set(safety.near_miss_ids) - self._near_ids
        if new_near:
            self.near_misses += len(new_near)
            self.close_calls_xy_m.append((pose.x_m, pose.y_m))
        self._near_ids = set(safety.near_miss_ids) | set(safety.collision_ids)
        if self.recorder is not None:
            self._record(pose, step, report, label, safety)

    def _record(self, pose, step: int, report, label: Label, safety) -> None:
        rec, t_s, navigator = self.recorder, self.world.time_s, self.navigator
        rec.pose(t_s, pose.x_m, pose.y_m, pose.yaw_rad)
        nearest = None if math.isinf(safety.min_clearance_m) else safety.min_clearance_m
        rec.step(
            StepRecord(
                step=step,
                t_s=t_s,
                x_m=pose.x_m,
                y_m=pose.y_m,
                yaw_rad=pose.yaw_rad,
                speed_mps=self.world.agent_speed_mps(),
                v_mps=report.speed_mps,
                omega_radps=report.yaw_rate_radps,
                label=label.key,
                nearest_vehicle_m=nearest,
                waiting=report.waiting,
                escape=report.escape,
                to_goal_m=self._to_goal_m(pose),
            )
        )
        if step % VEHICLES_EVERY_STEPS == 0:
            rec.vehicles(t_s, self.world.nearby_obstacles(VEHICLES_LOGGED_RANGE_M))
        if navigator.task != self._task_logged:
            reason = "initial" if self._task_logged is None else "relaxation"
            rec.task(t_s, str(navigator.task), reason)
            self._task_logged = navigator.task
        decisions = self.policy.decisions
        if len(decisions) > self._decisions_logged:
            for decision in decisions[self._decisions_logged :]:
                rec.relaxation(t_s, decision.as_record())
            self._decisions_logged = len(decisions)
            rec.relaxed_regions(t_s, self._relaxed_region_records())
        if report.replanned and navigator.task_plan is not None:
            path = navigator.global_path
            found = path is not None and path.found
            rec.plan(
                t_s,
                navigator.task_plan.regions,
                path.length_m if found else None,
                path.smoothed_xy_m if found else None,
                report.reason or "replanned",
            )

    def _relaxed_region_records(self) -> list[dict]:
        records = []
        region_map = self.navigator.region_map
        for name in self.policy.relaxed:  # instance names: every piece is relaxed
            pieces = region_map.indices_of_instance.get(name) if region_map is not None else None
            if not pieces:
                continue
            cells = np.concatenate([region_map.cells_of(index) for index in pieces])
            rows, cols = np.unravel_index(cells, self.semantic.shape)
            xs, ys = self.semantic.cell_centre(rows, cols)
            records.append(
                {
                    "region": name,
                    "label": region_map.regions[pieces[0]].label,
                    "cells_xy_m": np.column_stack([xs, ys]).round(2).tolist(),
                    "cell_size_m": self.semantic.resolution_m,
                }
            )
        return records

    def relaxed_cells_xy_m(self) -> np.ndarray:
        cells = [np.asarray(r["cells_xy_m"]) for r in self._relaxed_region_records()]
        return np.vstack(cells) if cells else np.zeros((0, 2))


def run_episode_isolated(
    request: EpisodeRequest, timeout_s: float = DEFAULT_TIMEOUT_S, progress: bool = False
) -> EpisodeOutcome:
    """Run one episode in a worker process; a crash there is a failed episode, not an error.

    A user's mistake the worker found (an RcrError) is raised here, as it was there: it is
    no crash, and running it again would only repeat it.
    """
    result = run_in_worker(_run_in_worker, request, progress, timeout_s=timeout_s)
    if result.ok and isinstance(result.value, RcrError):
        raise result.value
    if result.ok:
        return result.value
    scenario = _scenario_or_none(request)
    _note_crash(planned_log_path(request, scenario), result)
    return crashed_outcome(
        request, f"worker failed: {result.failure}", wall_s=result.wall_s, scenario=scenario
    )


def _note_crash(log_path: Path | None, result: WorkerResult) -> None:
    """Say beside the episode's log why its worker failed, so that the analysis of the
    folder can tell (the dead worker wrote nothing, and its log is cut off mid-write)."""
    if log_path is None:
        return
    try:
        write_crash_note(
            log_path,
            result.cause or "the worker failed",
            exit_code=result.exit_code,
            failure=result.failure,
            wall_s=round(result.wall_s, 2),
            rcr_sumo_version=__version__,
        )
    except OSError:
        pass  # no output folder yet (it died before making it): nothing to note beside


def run_episode_retrying(
    request: EpisodeRequest, timeout_s: float = DEFAULT_TIMEOUT_S, retries: int = 1
) -> EpisodeOutcome:
    """:func:`run_episode_isolated`, run again up to ``retries`` times if its worker died.

    A user's error (RcrError) is raised at once, never retried.

    libsumo occasionally segfaults in a run that repeats cleanly (seen in batches of two
    parallel workers); a batch should not lose the episode to that. A crash that repeats is
    recorded as the failed episode it is, with every failure in its reason.
    """
    failures = []
    while True:
        outcome = run_episode_isolated(request, timeout_s)
        if not outcome.crashed or len(failures) >= retries:
            break
        failures.append(outcome.reason)
    if failures:
        reason = (
            f"{outcome.reason} (after {len(failures)} crashed attempt(s): {'; '.join(failures)})"
        )
        outcome = replace(outcome, reason=reason)
    return outcome


def _run_in_worker(request: EpisodeRequest, progress: bool) -> EpisodeOutcome | RcrError:
    # An RcrError comes back as a value, not as a failure: the parent re-raises it (one
    # line, exit 2) instead of reporting a crashed worker with a traceback.
    try:
        return run_episode(request, print_progress if progress else None)
    except RcrError as error:
        return error


def print_progress(time_s: float, to_goal_m: float, relaxations: int, final: str) -> None:
    """A one-line progress report on stderr (as eval's), rewritten in place on a terminal;
    stdout keeps only the result table, for a pipe or a file."""
    import sys

    line = f"t = {time_s:6.1f} s   to goal {to_goal_m:6.1f} m   relaxations {relaxations}"
    if final:
        line += f"   -> {final}"
    terminal = sys.stderr.isatty()
    end = "\n" if final or not terminal else "\r"
    if final or terminal or int(time_s) % 10 == 0:
        print(line, end=end, file=sys.stderr, flush=True)
