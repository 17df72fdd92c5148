"""The crossing guard at work: asks :func:`~rcr_sumo.planning.crossing.decide_crossing`
about the road or crosswalk the path enters next, and cuts the path at the kerb to wait.

The decision itself is a pure function (:mod:`rcr_sumo.planning.crossing`); this is what
gathers its inputs each step from the world and the agent's map (the stretch ahead, the
vehicles, the light, the vehicles' routes) and keeps the path's samples between steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import numpy as np

from rcr_sumo.planning.crossing import (
    CrossingConfig,
    CrossingDecision,
    CrossingStretch,
    PathSamples,
    decide_crossing,
    find_stretch,
    hold_distance_m,
    stopping_distance_m,
)
from rcr_sumo.planning.crossing_watch import (
    HOLD,
    HURRY,
    STEP_BACK,
    CrossingEscape,
    entered_m,
    watch_crossing,
)
from rcr_sumo.planning.dwa import DwaConfig, RobotState
from rcr_sumo.sim.interface import MovingObstacle, PedestrianSignal, World
from rcr_sumo.sim.perception import AgentMap

# an agent that must wait backs off from the edge of the street only once it has (nearly)
# stopped there (see CrossingConfig.back_off_m); faster, it brakes first
BACKING_OFF_SPEED_MPS = 0.1


class CrossingGuard:
    """One agent's guard; :attr:`decision` is its last word (cleared each step)."""

    def __init__(self, world: World, agent_map: AgentMap, config: CrossingConfig, dwa: DwaConfig):
        self.world = world
        self.config = config
        self.dwa = dwa
        self._agent_map = agent_map
        self.decision = CrossingDecision(False)
        self.escape: CrossingEscape | None = None  # on the crossing: its way out, if needed
        self.backing_off = False  # waiting, back from the street's edge (see path_for)
        # the reading of the current path, with the path array it was made from
        self._samples: tuple[np.ndarray, PathSamples] | None = None

    @property
    def vehicle_range_m(self) -> float:
        """How far around the agent the guard needs to see vehicles (0 when it is off)."""
        return self.config.vehicle_range_m if self.config.enabled else 0.0

    @property
    def waiting(self) -> str:
        """Why the agent holds at the kerb ("red signal", ...); "" when it does not."""
        return self.decision.reason if self.decision.wait else ""

    @property
    def hurrying(self) -> bool:
        """On the crossing with a vehicle coming: on to the far side at top speed."""
        return self.escape is not None and self.escape.move == HURRY

    @property
    def stepping_back(self) -> bool:
        """On the crossing with a vehicle coming: back to the kerb the agent came from."""
        return self.escape is not None and self.escape.move == STEP_BACK

    def clear(self) -> None:
        self.decision = CrossingDecision(False)
        self.escape = None
        self.backing_off = False

    def path_for(
        self,
        xy_m: tuple[float, float],
        state: RobotState,
        path_xy: np.ndarray,
        seen: Sequence[MovingObstacle],
    ) -> tuple[np.ndarray, bool]:
        """(path for the DWA, brake now?): the full path, or the path up to the kerb.

        A waiting agent brakes once it could not stop before the kerb point after one more
        step at the top of its dynamic window; until then the DWA follows the path cut at
        the kerb (and slows down towards its end).
        """
        if not self.config.enabled:
            return path_xy, False
        cfg, dwa = self.config, self.dwa
        label_at = self._agent_map.label_at
        samples = self._samples_of(path_xy)
        agent_s = samples.locate(xy_m)
        stretch = find_stretch(samples, agent_s, xy_m, label_at, cfg)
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
        self.decision = decision = decide_crossing(
            stretch, stopping_m, vehicles, signal, cfg, routes_for, dwa.max_speed_mps
        )
        if not decision.wait:
            return self._watched(samples, agent_s, state, stretch, vehicles, routes_for, path_xy)
        if stretch.entry_m < cfg.back_off_m and state.speed_mps <= BACKING_OFF_SPEED_MPS:
            self.backing_off = True
            return self._back_off(samples, agent_s, xy_m, cfg.back_off_m - stretch.entry_m), False
        kerb_m = hold_distance_m(samples, agent_s, stretch, label_at, cfg)
        faster = min(state.speed_mps + dwa.max_accel_mps2 * dwa.dt_s, dwa.max_speed_mps)
        reach_m = faster * dwa.dt_s + stopping_distance_m(faster, dwa)
        if kerb_m <= reach_m + cfg.sample_step_m:
            return path_xy, True
        return samples.between(agent_s, agent_s + kerb_m), False

    def _back_off(self, samples, agent_s, xy_m, distance_m) -> np.ndarray:
        """A path from the agent straight back, against the path's direction where it
        stands, ``distance_m`` (and one sample) long: the path behind the agent may be
        gone with a replan."""
        ahead = samples.point_at(agent_s + self.config.sample_step_m) - samples.point_at(agent_s)
        norm = float(np.hypot(*ahead))
        if norm == 0.0:
            return np.asarray([xy_m], float)
        step_m = self.config.sample_step_m
        steps = np.arange(0.0, distance_m + 2 * step_m, step_m)
        return np.asarray(xy_m, float) - steps[:, None] * (ahead / norm)

    def _watched(self, samples, agent_s, state, stretch, vehicles, routes_for, path_xy):
        """(path, brake?) on the way over: the path on, or (a vehicle that would reach the
        line before the agent is across, and stepping back clears sooner) the path back to
        the kerb the agent came from, or (neither clears, and where it stops is out of every
        vehicle's way) a stop where it is."""
        if not (self.config.watch_on_crossing and stretch.on_crossing and vehicles):
            return path_xy, False
        back_m = entered_m(samples, agent_s, self._agent_map.label_at, self.config)
        self.escape = watch_crossing(
            samples,
            agent_s,
            state.yaw_rad,
            state.speed_mps,
            stretch,
            back_m,
            vehicles,
            routes_for,
            self.config,
            self.dwa,
        )
        if self.escape is not None and self.escape.move == HOLD:
            return path_xy, True
        if self.escape is None or self.escape.move != STEP_BACK:
            return path_xy, False
        return samples.between(self.escape.back_to_s_m, agent_s)[::-1].copy(), False

    def _samples_of(self, path_xy: np.ndarray) -> PathSamples:
        if self._samples is None or self._samples[0] is not path_xy:  # a new path
            self._samples = (path_xy, PathSamples.of(path_xy, self.config.sample_step_m))
        return self._samples[1]

    def _signal_for(self, stretch: CrossingStretch) -> PedestrianSignal | None:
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
