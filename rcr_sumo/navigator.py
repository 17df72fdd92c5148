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
6. asks the crossing guard (:mod:`rcr_sumo.navigation.crossing_guard`, whose rules are
   :mod:`rcr_sumo.planning.crossing`) whether the road or crosswalk ahead may be entered
   now; if not, the agent stops at the kerb;
7. runs the DWA against the global path and the moving obstacles and applies its command.

The task is an LTL :class:`~rcr_sumo.ltl.Formula` held by the navigator; :meth:`set_task`
replaces it and forces a replan (the Büchi run restarts from the new automaton's initial
state in the current region).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from rcr_sumo.errors import (
    PlanningError,
    require_integer,
    require_non_negative,
    require_positive,
)
from rcr_sumo.ltl import BuchiAutomaton, Formula, parse
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.navigation.crossing_guard import CrossingGuard
from rcr_sumo.navigation.local_control import Odometer, dwa_circles, local_command
from rcr_sumo.navigation.planner import Planner
from rcr_sumo.navigation.replan_schedule import ReplanSchedule
from rcr_sumo.navigation.standing_obstacles import StandingObstacles
from rcr_sumo.navigation.task_tracker import TaskTracker
from rcr_sumo.planning.crossing import CrossingConfig, CrossingDecision
from rcr_sumo.planning.dwa import (
    DwaCommand,
    DwaConfig,
    RobotState,
    brake_command,
    remaining_path,
)
from rcr_sumo.planning.global_path import CostMapConfig, GlobalPath
from rcr_sumo.planning.task_plan import TaskPlan
from rcr_sumo.planning.task_policy import PlanContext, TaskPolicy
from rcr_sumo.regions.growing import RegionConfig, RegionMap, split_instances
from rcr_sumo.regions.transition_system import TransitionSystem
from rcr_sumo.relaxation.rewrite import negative_occurrences
from rcr_sumo.sim.interface import MovingObstacle, World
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
    goal_tolerance_m: float = 0.75  # the goal is reached this close to the path's end
    min_replan_interval_s: float = 1.0  # contradictions farther off replan at most this often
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
    # an agent that has stayed within stuck_radius_m this long, nothing holding it at a
    # kerb, replans from where it stands: on a known map nothing else replans, and a DWA
    # that overshot the narrow mouth of a crosswalk circled 0.5 m from it for 554 s
    # (village-known reactive 57 at a1a031a; its path's next point lay past a road corner)
    stuck_replan_s: float = 10.0
    stuck_radius_m: float = 1.0  # not moving: staying within this distance of a point
    # the DWA predicts the vehicles a world can route along their routes (False: along
    # their velocities, as it did before routes existed)
    dwa_vehicle_routes: bool = True

    def __post_init__(self) -> None:
        if self.cost_map.robot_radius_m != self.dwa.robot_radius_m:
            raise PlanningError("cost_map and dwa must use the same robot_radius_m")
        require_positive(
            self,
            "goal_tolerance_m",
            "min_replan_interval_s",
            "far_replan_interval_s",
            "path_watch_m",
            "periodic_replan_s",
            "trigger_check_interval_s",
            "stuck_replan_s",
            "stuck_radius_m",
        )
        require_non_negative(
            self,
            "urgent_change_distance_m",
            "far_change_distance_m",
            "static_speed_mps",
            "static_range_m",
        )
        require_integer(self, "max_task_revisions_per_step")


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
    escape: str = ""  # on the crossing: "hurry", "step back" or "hold" for a vehicle; "" when not


@dataclass(frozen=True)
class NavigationResult:
    status: NavigationStatus
    steps: int
    time_s: float
    replans: int
    reason: str = ""
    tasks: tuple[Formula, ...] = ()  # every task planned for, in order


def _road_priced(config: NavigatorConfig, free_labels: np.ndarray) -> NavigatorConfig:
    """The config the planner works with: ``relaxed_road_cost`` at 1 where the first task
    lets the agent on roads anyway (full relaxation: no road of it is relaxed)."""
    if Label.ROAD not in free_labels or config.cost_map.relaxed_road_cost == 1.0:
        return config
    return replace(config, cost_map=replace(config.cost_map, relaxed_road_cost=1.0))


def _free_labels(task: Formula) -> np.ndarray:
    """The walkable labels the task never constrains (their class proposition occurs in it
    only positively, or not at all): newly seen cells of these cannot break a plan."""
    constrained = negative_occurrences(task)
    walkable = (Label.SIDEWALK, Label.CROSSWALK, Label.ROAD, Label.GRASS)
    return np.array([label for label in walkable if label.key not in constrained], np.uint8)


def _instances(world: World, ground_instances: SemanticMap | None) -> SemanticMap:
    """The world's ground map split into instances (this sidewalk, that crossing), as the
    sensor reports them for region names; ``ground_instances`` if given (and fitting)."""
    if ground_instances is None:
        return split_instances(world.ground_map)
    if ground_instances.shape != world.ground_map.shape:
        raise PlanningError("ground_instances must be the world's ground map split into instances")
    return ground_instances


def _within(obstacles, xy_m: tuple[float, float], range_m: float) -> list[MovingObstacle]:
    x_m, y_m = xy_m
    return [o for o in obstacles if math.hypot(o.x_m - x_m, o.y_m - y_m) <= range_m]


def _standing_obstacles(config: NavigatorConfig) -> StandingObstacles:
    """The obstacles standing on the path, to be planned around, as ``config`` sets them."""
    return StandingObstacles(
        config.static_speed_mps,
        config.static_range_m,
        config.cost_map.robot_radius_m,
        config.min_replan_interval_s,
    )


class Navigator:
    """One agent's perceive-plan-act loop in a world (see the module docstring).

    Its parts (:mod:`rcr_sumo.navigation`): the replan schedule, the planner (with the
    regions of what the agent has seen and the standing obstacles), the task tracker and the
    crossing guard.
    """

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
        self.sensor = SemanticLidar(_instances(world, ground_instances), config.sensor)
        agent_map = self.sensor.agent_map
        self._tracker = TaskTracker(parse(task) if isinstance(task, str) else task)
        free = _free_labels(self._tracker.task)
        self._schedule = ReplanSchedule(config, agent_map, world.ground_map, free)
        standing = _standing_obstacles(config)
        planning = _road_priced(config, free)
        self._planner = Planner(agent_map, self.goal_xy_m, planning, standing, self._tracker)
        self._odometer = Odometer()
        self._guard = CrossingGuard(world, agent_map, config.crossing, config.dwa)
        self._reason = ""  # why the plan failed or the task broke ("" while running)
        self.replans = 0
        self.tasks: list[Formula] = [self._tracker.task]
        self.status = NavigationStatus.RUNNING

    # --- the task ----------------------------------------------------------------------
    @property
    def task(self) -> Formula:
        return self._tracker.task

    @property
    def buchi(self) -> BuchiAutomaton:
        return self._tracker.buchi

    def set_task(self, task: Formula | str) -> None:
        """Replace the task; the next step replans for it."""
        task = parse(task) if isinstance(task, str) else task
        if task == self._tracker.task:
            return
        self._tracker.restart(task)
        self._schedule.new_task(_free_labels(task))
        self.tasks.append(task)
        if self.status in (NavigationStatus.NO_PLAN, NavigationStatus.VIOLATED):
            self.status = NavigationStatus.RUNNING

    # --- what the agent currently believes ---------------------------------------------
    @property
    def region_map(self) -> RegionMap | None:
        return self._planner.regions.region_map

    @property
    def transition_system(self) -> TransitionSystem | None:
        return self._planner.ts

    @property
    def task_plan(self) -> TaskPlan | None:
        return self._planner.plan

    @property
    def global_path(self) -> GlobalPath | None:
        return self._planner.path

    @property
    def buchi_states(self) -> frozenset[int] | None:
        return self._tracker.states

    @property
    def crossing(self) -> CrossingDecision:
        """The crossing guard's last word."""
        return self._guard.decision

    # --- the loop ----------------------------------------------------------------------
    def run(self, max_steps: int) -> NavigationResult:
        """Step until the goal is reached, planning fails, or ``max_steps`` steps."""
        report = None
        for count in range(1, max_steps + 1):
            report = self.step()
            if report.status is not NavigationStatus.RUNNING:
                return self._result(report.status, count, report.reason)
        return self._result(NavigationStatus.TIMEOUT, max_steps, report.reason if report else "")

    def step(self) -> StepReport:
        """One control step: perceive, track the task, replan if needed, command, advance."""
        pose = self.world.agent_pose()
        self._odometer.at(pose.x_m, pose.y_m)
        observation = self.sensor.observe(pose)
        self._note_map_change(observation, pose)
        replanned = False
        has_path = self._planner.path is not None
        if self._running() and self._schedule.replan_due(self.world.time_s, has_path):
            self._replan_with_policy(pose)
            replanned = True
        elif self._running() and self._trigger_due():
            replanned = self._check_trigger(pose)
        if self._running():
            self._track_task(pose)
        self._guard.clear()
        command = self._command(pose) if self._running() else None
        if command is None:
            command = self._stop_command()
        if self._planner.note_kerb_wait(self.world.time_s, self._guard.decision):
            self._schedule.replan_soon()  # a crossing that held the agent long was priced
        self._schedule.note_progress(self.world.time_s, pose, bool(self._guard.waiting))
        self.world.apply_command(command.speed_mps, command.yaw_rate_radps)
        self.world.step()
        return StepReport(
            self.world.time_s,
            self.status,
            command.speed_mps,
            command.yaw_rate_radps,
            replanned,
            self._tracker.region,
            self._reason,
            self._guard.waiting,
            self._guard.escape.move if self._guard.escape is not None else "",
        )

    def _running(self) -> bool:
        return self.status is NavigationStatus.RUNNING

    # --- perception, planning and the policy -------------------------------------------
    def _note_map_change(self, observation, pose) -> None:
        if not observation.newly_seen.any():
            return
        self._planner.regions.note_seen(observation.window)
        if self._planner.path is not None:
            self._schedule.note_new_ground(observation, self._planner.path, (pose.x_m, pose.y_m))

    def _replan_with_policy(self, pose) -> None:
        self._schedule.trigger_checked(self.world.time_s)
        for _ in range(self.config.max_task_revisions_per_step + 1):
            context = self._replan(pose)
            if self.policy is None or context is None:
                return
            revised = self.policy.revise(context)
            if revised is None or revised == self.task:
                return
            self.set_task(revised)

    def _trigger_due(self) -> bool:
        due = self._schedule.trigger_due(self.world.time_s, self._planner.path)
        return self.policy is not None and due

    def _check_trigger(self, pose) -> bool:
        """Show the policy the current plan with the path left from here (no replan: its
        ``d_robot`` is the context path's length, so trimming the walked part is all it
        needs). A revised task is planned for at once; True if that happened."""
        self._schedule.trigger_checked(self.world.time_s)
        path = self._planner.path
        left = replace(path, smoothed_xy_m=remaining_path(path.smoothed_xy_m, (pose.x_m, pose.y_m)))
        context = self._context(self._tracker.region, pose, left)
        revised = self.policy.revise(context)
        if revised is None or revised == self.task:
            return False
        self.set_task(revised)
        self._replan_with_policy(pose)
        return True

    def _replan(self, pose) -> PlanContext | None:
        """Plan afresh; what the policy is to be shown (None: the agent is in no region)."""
        self._schedule.planned(self.world.time_s)
        self.replans += 1
        attempt = self._planner.replan((pose.x_m, pose.y_m))
        if attempt.found:
            self.status = NavigationStatus.RUNNING
            self._reason = ""
        else:
            self._fail(NavigationStatus.NO_PLAN, attempt.reason)
        if attempt.start_region is None:
            return None
        plan = self._planner.plan
        return self._context(attempt.start_region, pose, self._planner.path if plan.found else None)

    def _context(self, start: str, pose, path: GlobalPath | None) -> PlanContext:
        return PlanContext(
            self.task,
            self._planner.plan,
            self._planner.ts,
            start,
            path,
            (pose.x_m, pose.y_m),
            self.goal_xy_m,
            self.world.time_s,
            self._odometer.walked_m,
        )

    def _fail(self, status: NavigationStatus, reason: str) -> None:
        self.status = status
        self._reason = reason

    def _track_task(self, pose) -> None:
        ts, snap_m = self._planner.ts, self.config.cost_map.start_snap_m
        if (broken := self._tracker.walk_to(ts, pose.x_m, pose.y_m, snap_m)) is not None:
            self._fail(NavigationStatus.VIOLATED, f"entering {broken} broke the task")
        self._schedule.note_region(self._tracker.region, pose, self._planner.path)

    # --- commands ----------------------------------------------------------------------
    def _command(self, pose) -> DwaCommand | None:
        path = self._planner.path
        if path is None or not path.found:
            return None
        if self._at_the_end(pose, path):
            self.status = NavigationStatus.REACHED
            return None
        state = self._robot_state(pose.x_m, pose.y_m, pose.yaw_rad)
        dwa, xy_m = self.config.dwa, (pose.x_m, pose.y_m)
        seen = self.world.nearby_obstacles(max(dwa.obstacle_range_m, self._guard.vehicle_range_m))
        near = _within(seen, xy_m, dwa.obstacle_range_m)
        self._planner.reroute_around_standing(xy_m, near, self.world.time_s)
        path = self._planner.path
        path_xy, brake = self._guard.path_for(xy_m, state, path.smoothed_xy_m, seen)
        if brake:
            return brake_command(state, dwa)
        circles = dwa_circles(self.world, near, dwa, self.config.dwa_vehicle_routes)
        return local_command(
            state, path_xy, path.corridor, circles, dwa, self._guard, self.config.crossing
        )

    def _at_the_end(self, pose, path: GlobalPath) -> bool:
        """At the end of the path, in the plan's final region."""
        end = path.smoothed_xy_m[-1]
        near_end = math.hypot(end[0] - pose.x_m, end[1] - pose.y_m) <= self.config.goal_tolerance_m
        return near_end and self._tracker.region == self._planner.plan.regions[-1]

    def _stop_command(self) -> DwaCommand:
        """Brake within the limits, along the profile the DWA's admissibility relied on."""
        return brake_command(self._robot_state(), self.config.dwa)

    def _robot_state(self, x_m: float = 0.0, y_m: float = 0.0, yaw_rad: float = 0.0) -> RobotState:
        world = self.world
        return RobotState(x_m, y_m, yaw_rad, world.agent_speed_mps(), world.agent_yaw_rate_radps())

    def _result(self, status: NavigationStatus, steps: int, reason: str) -> NavigationResult:
        return NavigationResult(
            status, steps, self.world.time_s, self.replans, reason, tuple(self.tasks)
        )
