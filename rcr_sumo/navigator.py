"""The agent's loop: perceive -> update map -> (re)plan when needed -> command.

:class:`Navigator` owns one agent in one :class:`~rcr_sumo.sim.interface.World`. Each
:meth:`Navigator.step`:

1. reads the pose and lets the semantic sensor reveal the ground around it;
2. advances the task's Büchi state when the agent has entered another region (so a task
   such as ``F(a & F b)`` keeps the progress it made; a violated task shows up as an empty
   state set);
3. replans (regions -> transition system -> product search -> grid path) when there is no
   plan yet, the task changed, or newly seen ground contradicts the plan: a cell next to the
   path left that is void, a building, or of a class the task constrains (at once if it is
   close, otherwise at most every ``min_replan_interval_s``). Ground that only confirms the
   plan (a sidewalk where the optimistic map assumed one could walk) waits for the periodic
   replan (``periodic_replan_s``), which picks up shortcuts;
4. asks the optional :class:`TaskPolicy` whether to change the task after each plan (the
   relaxation stage plugs in here: it sees the plan or the "no plan" reason, and may return
   a relaxed formula, which is planned for at once);
5. every ``trigger_check_interval_s`` between plans, shows the policy the plan again with
   the path that is left (the relaxation trigger is checked as the agent moves, not only
   when it replans);
6. asks the crossing guard (:mod:`rcr_sumo.planning.crossing`) whether the road or
   crosswalk ahead may be entered now; if not, the agent stops at the kerb;
7. runs the DWA against the global path and the moving obstacles and applies its command.

The task is an LTL :class:`~rcr_sumo.ltl.Formula` held by the navigator; :meth:`set_task`
replaces it and forces a replan (the Büchi run restarts from the new automaton's initial
state in the current region).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from functools import partial
from typing import Protocol

import numpy as np

from rcr_sumo.errors import PlanningError
from rcr_sumo.ltl import BuchiAutomaton, Formula, parse, to_buchi
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.planning.crossing import (
    CrossingConfig,
    CrossingDecision,
    PathSamples,
    decide_crossing,
    find_stretch,
    hold_distance_m,
    stopping_distance_m,
)
from rcr_sumo.planning.dwa import (
    Circle,
    DwaCommand,
    DwaConfig,
    RobotState,
    brake_command,
    distance_to_polyline,
    dwa_control,
    remaining_path,
)
from rcr_sumo.planning.global_path import CostMapConfig, GlobalPath, plan_global_path
from rcr_sumo.planning.task_plan import (
    TaskPlan,
    advance_buchi_states,
    corridor_regions,
    initial_buchi_states,
    plan_task,
)
from rcr_sumo.regions.growing import RegionConfig, RegionGrower, RegionMap, split_instances
from rcr_sumo.regions.transition_system import TransitionSystem, build_transition_system
from rcr_sumo.relaxation.rewrite import negative_occurrences
from rcr_sumo.sim.interface import World
from rcr_sumo.sim.perception import SemanticLidar, SensorConfig


class NavigationStatus(Enum):
    RUNNING = "running"
    REACHED = "reached"  # at the end of an accepting plan
    NO_PLAN = "no_plan"  # the task cannot be satisfied on what the agent knows
    VIOLATED = "violated"  # the run so far already broke the task
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class NavigatorConfig:
    dwa: DwaConfig = DwaConfig()
    cost_map: CostMapConfig = CostMapConfig()
    regions: RegionConfig = RegionConfig()
    sensor: SensorConfig = SensorConfig()
    goal_tolerance_m: float = 0.75
    min_replan_interval_s: float = 1.0
    urgent_change_distance_m: float = 5.0  # contradictions this close replan at once
    far_change_distance_m: float = 15.0  # contradictions further off ...
    far_replan_interval_s: float = 3.0  # ... replan this long after the last plan
    # newly seen cells this close to the path left contradict it (the robot's radius and
    # half a cell's diagonal: the robot's body would touch them)
    path_watch_m: float = 0.5
    periodic_replan_s: float = 5.0  # any map change replans at least this often
    static_speed_mps: float = 0.2  # obstacles slower than this are planned around globally
    static_range_m: float = 12.0  # standing obstacles this close can reroute the path
    max_task_revisions_per_step: int = 50  # bound on policy rewrites within one step
    crossing: CrossingConfig = CrossingConfig()
    # the policy sees the path left this often between plans (the trigger fires as the
    # agent moves, e.g. when a detour turns out longer than the straight line allows)
    trigger_check_interval_s: float = 2.0

    def __post_init__(self) -> None:
        if self.cost_map.robot_radius_m != self.dwa.robot_radius_m:
            raise PlanningError("cost_map and dwa must use the same robot_radius_m")
        names = (
            "goal_tolerance_m",
            "min_replan_interval_s",
            "far_replan_interval_s",
            "path_watch_m",
            "periodic_replan_s",
            "trigger_check_interval_s",
        )
        for name in names:
            if not getattr(self, name) > 0:
                raise PlanningError(f"NavigatorConfig.{name} must be positive")
        if self.max_task_revisions_per_step < 0:
            raise PlanningError("max_task_revisions_per_step must be >= 0")


@dataclass(frozen=True)
class PlanContext:
    """What a task policy sees after each planning attempt."""

    task: Formula
    plan: TaskPlan
    transition_system: TransitionSystem
    start_region: str
    path: GlobalPath | None  # the grid path for ``plan`` (None when there is no plan)
    agent_xy_m: tuple[float, float]
    goal_xy_m: tuple[float, float] | None
    time_s: float


class TaskPolicy(Protocol):
    """Decides, after a plan, whether the task should change (e.g. relax a constraint)."""

    def revise(self, context: PlanContext) -> Formula | None:
        """A new task to plan for, or None to keep the current one."""
        ...


@dataclass(frozen=True)
class StepReport:
    time_s: float
    status: NavigationStatus
    speed_mps: float
    yaw_rate_radps: float
    replanned: bool
    region: str | None
    reason: str = ""
    waiting: str = ""  # why the agent holds at the kerb ("red signal", ...); "" when not


@dataclass(frozen=True)
class NavigationResult:
    status: NavigationStatus
    steps: int
    time_s: float
    replans: int
    reason: str = ""
    tasks: tuple[Formula, ...] = ()  # every task planned for, in order


@dataclass
class _PlanState:
    region_map: RegionMap | None = None
    ts: TransitionSystem | None = None
    plan: TaskPlan | None = None
    path: GlobalPath | None = None
    planned_at_s: float = -math.inf
    map_version: int = -1
    replan_due_s: float | None = None  # when unplanned map changes are to be replanned for
    reason: str = ""


def _free_labels(task: Formula) -> np.ndarray:
    """The walkable labels the task never constrains (their class proposition occurs in it
    only positively, or not at all): newly seen cells of these cannot break a plan."""
    constrained = negative_occurrences(task)
    walkable = (Label.SIDEWALK, Label.CROSSWALK, Label.ROAD, Label.GRASS)
    return np.array([label for label in walkable if label.key not in constrained], np.uint8)


def _same_disc(a, b, tolerance_m: float = 0.3) -> bool:
    return math.hypot(a[0] - b[0], a[1] - b[1]) <= tolerance_m and abs(a[2] - b[2]) <= tolerance_m


class Navigator:
    """One agent's perceive-plan-act loop in a world (see the module docstring)."""

    def __init__(
        self,
        world: World,
        task: Formula | str,
        goal_xy_m: tuple[float, float] | None,
        config: NavigatorConfig = NavigatorConfig(),
        policy: TaskPolicy | None = None,
        ground_instances: SemanticMap | None = None,
    ):
        """``ground_instances``: ``split_instances(world.ground_map)``, if already computed
        (it takes seconds on a town; episodes on one town can share it)."""
        self.world = world
        self.config = config
        self.goal_xy_m = None if goal_xy_m is None else (float(goal_xy_m[0]), float(goal_xy_m[1]))
        self.policy = policy
        # The sensor reports instances (this sidewalk, that crossing), as region names need.
        if ground_instances is None:
            ground_instances = split_instances(world.ground_map)
        elif ground_instances.shape != world.ground_map.shape:
            raise PlanningError(
                "ground_instances must be the world's ground map split into instances"
            )
        self.sensor = SemanticLidar(ground_instances, config.sensor)
        self._grower = RegionGrower(config.regions)
        self._dirty: list[int] | None = None  # [r0, r1, c0, c1] seen since the last regrow
        self._task = parse(task) if isinstance(task, str) else task
        self._buchi: BuchiAutomaton = to_buchi(self._task)
        self._free_labels = _free_labels(self._task)
        self._buchi_states: frozenset[int] | None = None  # None: not started
        self._region: str | None = None
        self._plan = _PlanState()
        self._task_changed = True
        self._static_discs: list[tuple[float, float, float]] = []  # planned around
        self._path_retry_at_s = -math.inf
        self._trigger_checked_s = -math.inf  # when the policy last saw the plan
        self.crossing: CrossingDecision = CrossingDecision(False)  # the guard's last word
        # the guard's reading of the current path, with the path array it was made from
        self._samples: tuple[np.ndarray, PathSamples] | None = None
        self.replans = 0
        self.tasks: list[Formula] = [self._task]
        self.status = NavigationStatus.RUNNING

    # --- the task ----------------------------------------------------------------------
    @property
    def task(self) -> Formula:
        return self._task

    @property
    def buchi(self) -> BuchiAutomaton:
        return self._buchi

    def set_task(self, task: Formula | str) -> None:
        """Replace the task; the next step replans for it."""
        task = parse(task) if isinstance(task, str) else task
        if task == self._task:
            return
        self._task, self._buchi = task, to_buchi(task)
        self._free_labels = _free_labels(task)
        self._buchi_states = None
        self._task_changed = True
        self.tasks.append(task)
        if self.status in (NavigationStatus.NO_PLAN, NavigationStatus.VIOLATED):
            self.status = NavigationStatus.RUNNING

    # --- what the agent currently believes ---------------------------------------------
    @property
    def region_map(self) -> RegionMap | None:
        return self._plan.region_map

    @property
    def transition_system(self) -> TransitionSystem | None:
        return self._plan.ts

    @property
    def task_plan(self) -> TaskPlan | None:
        return self._plan.plan

    @property
    def global_path(self) -> GlobalPath | None:
        return self._plan.path

    @property
    def buchi_states(self) -> frozenset[int] | None:
        return self._buchi_states

    # --- the loop ----------------------------------------------------------------------
    def run(self, max_steps: int) -> NavigationResult:
        """Step until the goal is reached, planning fails, or ``max_steps`` steps."""
        report = None
        for count in range(1, max_steps + 1):
            report = self.step()
            if report.status is not NavigationStatus.RUNNING:
                return self._result(report.status, count, report.reason)
        status = NavigationStatus.TIMEOUT
        return self._result(status, max_steps, report.reason if report else "")

    def step(self) -> StepReport:
        """One control step: perceive, track the task, replan if needed, command, advance."""
        pose = self.world.agent_pose()
        observation = self.sensor.observe(pose)
        self._note_map_change(observation, pose)
        replanned = False
        if self.status is NavigationStatus.RUNNING and self._should_replan(pose):
            self._replan_with_policy(pose)
            replanned = True
        elif self.status is NavigationStatus.RUNNING and self._trigger_due():
            replanned = self._check_trigger(pose)
        if self.status is NavigationStatus.RUNNING:
            self._track_task(pose)
        self.crossing = CrossingDecision(False)
        command = self._command(pose) if self.status is NavigationStatus.RUNNING else None
        if command is None:
            command = self._stop_command()
        self.world.apply_command(command.speed_mps, command.yaw_rate_radps)
        self.world.step()
        return StepReport(
            self.world.time_s,
            self.status,
            command.speed_mps,
            command.yaw_rate_radps,
            replanned,
            self._region,
            self._plan.reason,
            self.crossing.reason if self.crossing.wait else "",
        )

    # --- perception and replanning -----------------------------------------------------
    def _note_map_change(self, observation, pose) -> None:
        if not observation.newly_seen.any():
            return
        self._grow_dirty_window(observation.window)
        if self._plan.path is None:
            return
        corridor = self._plan.path.corridor
        rows_slice, cols_slice = observation.window
        new_r, new_c = np.nonzero(observation.newly_seen)
        new_r = new_r + rows_slice.start
        new_c = new_c + cols_slice.start
        plan_state = self._plan
        if plan_state.replan_due_s is None:  # the periodic replan picks up shortcuts
            plan_state.replan_due_s = plan_state.planned_at_s + self.config.periodic_replan_s
        labels = self.sensor.agent_map.labels_of_cells(new_r, new_c)
        suspect = ~np.isin(labels, self._free_labels)
        if not suspect.any():
            return
        xs, ys = self.world.ground_map.cell_centre(new_r[suspect], new_c[suspect])
        in_corridor = ~corridor.blocked_at(xs, ys)
        if not in_corridor.any():
            return
        points = np.stack([xs[in_corridor], ys[in_corridor]], axis=1)
        left = remaining_path(self._plan.path.smoothed_xy_m, (pose.x_m, pose.y_m))
        on_path = distance_to_polyline(points, left) <= self.config.path_watch_m
        if not on_path.any():
            return
        close = np.hypot(points[on_path, 0] - pose.x_m, points[on_path, 1] - pose.y_m)
        nearest_m = float(close.min())
        cfg = self.config
        if nearest_m <= cfg.urgent_change_distance_m:
            plan_state.replan_due_s = -math.inf  # replan at once
        else:
            # a contradiction far ahead leaves the path's first part valid: the agent walks
            # on a little longer before paying for a replan
            far = nearest_m > cfg.far_change_distance_m
            wait_s = cfg.far_replan_interval_s if far else cfg.min_replan_interval_s
            plan_state.replan_due_s = min(plan_state.replan_due_s, plan_state.planned_at_s + wait_s)

    def _grow_dirty_window(self, window: tuple[slice, slice]) -> None:
        rows, cols = window
        box = [rows.start, rows.stop, cols.start, cols.stop]
        if self._dirty is None:
            self._dirty = box
        else:
            d = self._dirty
            self._dirty = [
                min(d[0], box[0]),
                max(d[1], box[1]),
                min(d[2], box[2]),
                max(d[3], box[3]),
            ]

    def _update_regions(self) -> RegionMap:
        """Regrow the regions of the tiles the sensor changed since the last call."""
        agent_map = self.sensor.agent_map
        plan_state = self._plan
        if plan_state.region_map is None or plan_state.map_version != agent_map.version:
            changed = None
            if plan_state.region_map is not None and self._dirty is not None:
                r0, r1, c0, c1 = self._dirty
                changed = (slice(r0, r1), slice(c0, c1))
            plan_state.region_map = self._grower.grow(
                agent_map.semantic_map, agent_map.known, changed
            )
            plan_state.map_version = agent_map.version
            self._dirty = None
        return plan_state.region_map

    def _should_replan(self, pose) -> bool:
        if self._task_changed or self._plan.path is None:
            return True
        due_s = self._plan.replan_due_s
        return due_s is not None and self.world.time_s >= due_s

    def _replan_with_policy(self, pose) -> None:
        self._trigger_checked_s = self.world.time_s
        for _ in range(self.config.max_task_revisions_per_step + 1):
            context = self._replan(pose)
            if self.policy is None or context is None:
                return
            revised = self.policy.revise(context)
            if revised is None or revised == self._task:
                return
            self.set_task(revised)

    def _trigger_due(self) -> bool:
        if self.policy is None or self._plan.path is None or not self._plan.path.found:
            return False
        # a little slack: clocks summed from dt steps drift below exact multiples
        since_s = self.world.time_s - self._trigger_checked_s
        return since_s >= self.config.trigger_check_interval_s - 1e-6

    def _check_trigger(self, pose) -> bool:
        """Show the policy the current plan with the path left from here (no replan).

        The policy's ``d_robot`` is the context path's length, so trimming the walked part
        is all it needs. A revised task is planned for at once; True if that happened.
        """
        self._trigger_checked_s = self.world.time_s
        path = self._plan.path
        left = replace(path, smoothed_xy_m=remaining_path(path.smoothed_xy_m, (pose.x_m, pose.y_m)))
        context = PlanContext(
            self._task,
            self._plan.plan,
            self._plan.ts,
            self._region,
            left,
            (pose.x_m, pose.y_m),
            self.goal_xy_m,
            self.world.time_s,
        )
        revised = self.policy.revise(context)
        if revised is None or revised == self._task:
            return False
        self.set_task(revised)
        self._replan_with_policy(pose)
        return True

    def _replan(self, pose) -> PlanContext | None:
        """Rebuild regions and TS from the agent's map, search the product, find the path."""
        plan_state = self._plan
        self._static_discs = []  # standing obstacles are stamped afresh after a full replan
        self._update_regions()
        plan_state.ts = build_transition_system(plan_state.region_map, self.goal_xy_m)
        self._task_changed = False
        plan_state.replan_due_s = None
        plan_state.planned_at_s = self.world.time_s
        self.replans += 1
        try:
            start = plan_state.ts.region_at(pose.x_m, pose.y_m, self.config.cost_map.start_snap_m)
        except PlanningError as error:
            self._fail(NavigationStatus.NO_PLAN, str(error))
            return None
        if self._buchi_states is None or self._region is None:
            self._buchi_states = initial_buchi_states(plan_state.ts, self._buchi, start)
            self._region = start
        if not self._buchi_states:
            plan = plan_task(plan_state.ts, self._buchi, start)  # explains the violation
            plan_state.plan, plan_state.path = plan, None
            self._fail(NavigationStatus.NO_PLAN, plan.reason)
            return self._context(plan, start, pose)
        plan = plan_task(plan_state.ts, self._buchi, start, self._buchi_states)
        plan_state.plan = plan
        if not plan.found:
            plan_state.path = None
            self._fail(NavigationStatus.NO_PLAN, plan.reason)
            return self._context(plan, start, pose)
        path = self._plan_path(pose, plan)
        if not path.found and self._static_discs:  # standing obstacles may block it all
            self._static_discs = []
            path = self._plan_path(pose, plan)
        plan_state.path = path
        if not path.found:
            self._fail(NavigationStatus.NO_PLAN, path.reason)
        else:
            self.status = NavigationStatus.RUNNING
            plan_state.reason = ""
        return self._context(plan, start, pose)

    def _plan_path(self, pose, plan: TaskPlan) -> GlobalPath:
        return plan_global_path(
            self._plan.ts,
            plan.waypoints,
            corridor_regions(self._plan.ts, self._buchi, plan),
            (pose.x_m, pose.y_m),
            self._path_goal(plan),
            self.config.cost_map,
            self._static_discs,
        )

    def _reroute_around_standing(self, pose, obstacles) -> None:
        """Replan the grid path (not the task) when a standing obstacle blocks it.

        The DWA dodges movers; one that stands still on the path is a local minimum for it
        (it would wait in front forever), so standing obstacles go into the cost map.
        """
        cfg = self.config
        discs = [
            (cx, cy, r)
            for o in obstacles
            if o.speed_mps < cfg.static_speed_mps
            and math.hypot(o.x_m - pose.x_m, o.y_m - pose.y_m) <= cfg.static_range_m
            for cx, cy, r in o.covering_circles()
        ]
        new = [d for d in discs if not any(_same_disc(d, old) for old in self._static_discs)]
        if not new or self.world.time_s < self._path_retry_at_s:
            return
        path = self._plan.path.smoothed_xy_m
        centres = np.array([(x, y) for x, y, _ in new])
        reach = np.array([r for _, _, r in new]) + cfg.cost_map.robot_radius_m
        if not np.any(distance_to_polyline(centres, path) < reach):
            return
        previous = self._static_discs
        self._static_discs = discs
        rerouted = self._plan_path(pose, self._plan.plan)
        if rerouted.found:
            self._plan.path = rerouted
        else:  # blocked for now: keep the old path, wait (the DWA brakes), retry later
            self._static_discs = previous
            self._path_retry_at_s = self.world.time_s + cfg.min_replan_interval_s

    def _path_goal(self, plan: TaskPlan) -> tuple[float, float] | None:
        ts = self._plan.ts
        if self.goal_xy_m is not None and plan.regions and plan.regions[-1] == ts.goal_region:
            return self.goal_xy_m
        return None

    def _context(self, plan: TaskPlan, start: str, pose) -> PlanContext:
        return PlanContext(
            self._task,
            plan,
            self._plan.ts,
            start,
            self._plan.path if plan.found else None,
            (pose.x_m, pose.y_m),
            self.goal_xy_m,
            self.world.time_s,
        )

    def _fail(self, status: NavigationStatus, reason: str) -> None:
        self.status = status
        self._plan.reason = reason

    # --- the task's progress -----------------------------------------------------------
    def _track_task(self, pose) -> None:
        ts = self._plan.ts
        region = ts.region_map.nearest_region(pose.x_m, pose.y_m, self.config.cost_map.start_snap_m)
        if region is None or region.name == self._region:
            return
        self._region = region.name
        self._buchi_states = advance_buchi_states(ts, self._buchi, self._buchi_states, region.name)
        if not self._buchi_states:
            self._fail(NavigationStatus.VIOLATED, f"entering {region.name} broke the task")

    # --- commands ----------------------------------------------------------------------
    def _command(self, pose) -> DwaCommand | None:
        path = self._plan.path
        if path is None or not path.found:
            return None
        end = path.smoothed_xy_m[-1]
        final_region = self._plan.plan.regions[-1]
        at_end = math.hypot(end[0] - pose.x_m, end[1] - pose.y_m) <= self.config.goal_tolerance_m
        if at_end and self._region == final_region:
            self.status = NavigationStatus.REACHED
            return None
        state = RobotState(
            pose.x_m,
            pose.y_m,
            pose.yaw_rad,
            self.world.agent_speed_mps(),
            self.world.agent_yaw_rate_radps(),
        )
        cfg = self.config
        guard = cfg.crossing.enabled
        reach_m = max(cfg.dwa.obstacle_range_m, cfg.crossing.vehicle_range_m if guard else 0.0)
        seen = self.world.nearby_obstacles(reach_m)
        near = [
            o
            for o in seen
            if math.hypot(o.x_m - pose.x_m, o.y_m - pose.y_m) <= cfg.dwa.obstacle_range_m
        ]
        self._reroute_around_standing(pose, near)
        path = self._plan.path
        obstacles = [
            Circle(cx, cy, o.vx_mps, o.vy_mps, r)
            for o in near
            for cx, cy, r in o.covering_circles()
        ]
        path_xy = path.smoothed_xy_m
        if guard:
            path_xy, hold = self._guard_crossing(pose, state, path_xy, seen)
            if hold:
                return brake_command(state, cfg.dwa)
        return dwa_control(state, path_xy, path.corridor, obstacles, cfg.dwa)

    def _guard_crossing(self, pose, state: RobotState, path_xy: np.ndarray, seen):
        """(path for the DWA, brake now?): the full path, or the path up to the kerb.

        A waiting agent brakes once it could not stop before the kerb point after one more
        step at the top of its dynamic window; until then the DWA follows the path cut at
        the kerb (and slows down towards its end).
        """
        cfg, dwa = self.config.crossing, self.config.dwa
        if self._samples is None or self._samples[0] is not path_xy:  # a new path
            self._samples = (path_xy, PathSamples.of(path_xy, cfg.sample_step_m))
        samples = self._samples[1]
        agent_s = samples.locate((pose.x_m, pose.y_m))
        here = (pose.x_m, pose.y_m)
        stretch = find_stretch(samples, agent_s, here, self.sensor.agent_map.label_at, cfg)
        if stretch is None:
            return path_xy, False
        # Vehicles are the boxes (SUMO's vehicles); circles are pedestrians, left to the DWA.
        vehicles = [o for o in seen if o.length_m > 0 and o.width_m > 0]
        signal = self._signal_for(stretch)
        stopping_m = stopping_distance_m(state.speed_mps, dwa)
        # where the vehicles are going, from worlds that can tell (asked only if needed)
        routes_of = getattr(self.world, "vehicle_routes", None)
        ids = [o.obstacle_id for o in vehicles]
        routes_for = None if routes_of is None else partial(routes_of, ids)
        self.crossing = decision = decide_crossing(
            stretch, stopping_m, vehicles, signal, cfg, routes_for
        )
        if not decision.wait:
            return path_xy, False
        kerb_m = hold_distance_m(samples, agent_s, stretch, self.sensor.agent_map.label_at, cfg)
        faster = min(state.speed_mps + dwa.max_accel_mps2 * dwa.dt_s, dwa.max_speed_mps)
        reach_m = faster * dwa.dt_s + stopping_distance_m(faster, dwa)
        if kerb_m <= reach_m + cfg.sample_step_m:
            return path_xy, True
        return samples.between(agent_s, agent_s + kerb_m), False

    def _signal_for(self, stretch):
        """The light of the crossing the path enters (worlds that can tell), else the one
        ahead of the agent's heading. Asked at the stretch's second sample and its middle:
        the first sample may sit on a raster cell just outside the simulator's crossing."""
        if stretch.on_crossing:
            return None  # the agent keeps going whatever the light says
        signal_at = getattr(self.world, "pedestrian_signal_at", None)
        if signal_at is None:
            return self.world.pedestrian_signal_ahead()
        line = stretch.line_xy_m
        for x_m, y_m in (line[min(1, len(line) - 1)], line[len(line) // 2]):
            signal = signal_at(float(x_m), float(y_m))
            if signal is not None:
                return signal
        return None

    def _stop_command(self) -> DwaCommand:
        """Brake within the limits, along the profile the DWA's admissibility relied on."""
        state = RobotState(
            0.0, 0.0, 0.0, self.world.agent_speed_mps(), self.world.agent_yaw_rate_radps()
        )
        return brake_command(state, self.config.dwa)

    def _result(self, status: NavigationStatus, steps: int, reason: str) -> NavigationResult:
        return NavigationResult(
            status, steps, self.world.time_s, self.replans, reason, tuple(self.tasks)
        )
