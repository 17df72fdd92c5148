"""The agent in live SUMO traffic: :class:`SumoWorld`, the :class:`~rcr_sumo.sim.interface.World`
the episodes run in, composed of one part per area of this package.

It starts SUMO with the net and the traffic (:mod:`.simulation`), adds the agent as a
person (:mod:`.person`), and every step moves that person to the pose the world integrated
from the navigator's command, so SUMO's vehicles react to it (:mod:`.lane_hold` keeps them
from changing lanes into it); it reports the vehicles near the agent (:mod:`.vehicles`),
where they are going (:mod:`.vehicle_routes`) and the pedestrian light of the crossing
ahead (:mod:`.traffic_lights`). No libsumo here: each part talks to SUMO for its own area,
through the API the :class:`~.simulation.Simulation` hands out: libsumo, or traci to sumo-gui
when the world is built with ``gui`` settings (then :attr:`SumoWorld.overlay` draws on it).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path

from rcr_sumo.caches import cache_root
from rcr_sumo.errors import SimulationError
from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.sim.interface import (
    MovingObstacle,
    PedestrianSignal,
    Pose,
    UnicycleAgent,
    VehicleRoute,
)
from rcr_sumo.sim.safety import SafetyConfig, SafetyReport, check_safety
from rcr_sumo.sim.sumo.config import SumoConfig, sumo_command
from rcr_sumo.sim.sumo.departure_hold import DepartureHold
from rcr_sumo.sim.sumo.footprints import within
from rcr_sumo.sim.sumo.gui import GuiError, GuiSettings
from rcr_sumo.sim.sumo.gui_overlay import GuiOverlay
from rcr_sumo.sim.sumo.home_net import HomeNet, home_net
from rcr_sumo.sim.sumo.lane_hold import LaneChangeHold
from rcr_sumo.sim.sumo.person import AGENT_PERSON_ID, AgentPerson, PlacementRecord
from rcr_sumo.sim.sumo.signal_phases import SignalState
from rcr_sumo.sim.sumo.simulation import CONNECTION_LOST, Simulation, sumo_errors
from rcr_sumo.sim.sumo.street_index import StreetIndex
from rcr_sumo.sim.sumo.streets import StreetGeometry
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sim.sumo.traffic_lights import TrafficLights
from rcr_sumo.sim.sumo.vehicle_routes import VehicleRoutes
from rcr_sumo.sim.sumo.vehicles import Vehicles


class SumoWorld(UnicycleAgent):
    """An agent among SUMO traffic (implements ``rcr_sumo.sim.interface.World``).

    Use as a context manager::

        with SumoWorld(net_path, traffic, ground_map, start, config, cache_dir) as world:
            world.apply_command(1.0, 0.0)
            world.step()

    ``net_path`` is the original net (the one ``ground_map`` was rasterised from); SUMO runs
    on its derived copy with the home edge (cached in ``cache_dir``). With ``gui`` it runs
    in sumo-gui, the same episode step for step. SUMO writes the outputs
    ``config.outputs`` asks for to ``outputs_prefix`` + ``.fcd.xml``... (None: none).
    """

    def __init__(
        self,
        net_path: str | Path,
        traffic: TrafficFiles,
        ground_map: SemanticMap,
        start: Pose,
        config: SumoConfig = SumoConfig(),  # noqa: B008 (frozen: one shared default is safe)
        cache_dir: str | Path | None = None,
        geometry: StreetGeometry | None = None,
        gui: GuiSettings | None = None,
        outputs_prefix: Path | None = None,
    ):
        self._net_path = Path(net_path)
        self._traffic = traffic
        self._ground_map = ground_map
        self._start = start
        self.config = config
        self._cache_dir = cache_root(cache_dir)
        self._geometry = geometry
        self._index: StreetIndex | None = None
        self._pose = start
        self._command = (0.0, 0.0)
        self._speed_mps = 0.0
        self._yaw_rate_radps = 0.0
        self._outputs_prefix = outputs_prefix  # SUMO's own outputs (SumoConfig.outputs)
        self._simulation = Simulation(gui)
        # what the episode draws in sumo-gui (None without a GUI)
        self.overlay = None if gui is None else GuiOverlay(self._simulation.api, gui)
        self._lights = TrafficLights(self._simulation)
        self._vehicles = Vehicles(self._simulation)
        self._routes = VehicleRoutes(self._lights)
        self._person = AgentPerson(config, self._vehicles, self._routes)
        self.placement: PlacementRecord = self._person.record  # how well SUMO kept it
        self._lane_hold = LaneChangeHold(
            config.lane_change_hold_m, config.agent_radius_m, self._vehicles
        )
        self.departures = DepartureHold(
            config.departure_hold_m, config.agent_radius_m, self._vehicles
        )
        self._sumo_step_wall_s = 0.0  # inside SUMO's own step, summed over step()

    # -- lifetime ------------------------------------------------------------------------

    def __enter__(self) -> SumoWorld:
        self.start()
        return self

    def __exit__(self, exc_type, exc, traceback) -> None:
        try:
            if exc_type is None:  # an episode that ended well: its last view
                self._save_screenshot()
        finally:
            self.close()
        if isinstance(exc, CONNECTION_LOST):  # any traci call may be the first to find out
            raise GuiError(
                f"sumo-gui went away at t={self.time_s:.1f} s (its window closed?): {exc}"
            ) from exc

    def start(self) -> None:
        net = home_net(self._net_path, self._cache_dir)
        geometry = self._geometry or StreetGeometry.cached(self._net_path, self._cache_dir)
        self._index = StreetIndex(geometry)
        command = sumo_command(net.path, self._traffic, self.config, self._outputs_prefix)
        self._simulation.start(command)
        try:
            with sumo_errors("SUMO could not add the agent"):
                self._add_agent(net)
                self._lights.read_links(geometry.crossing_ids)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        self._simulation.close()

    def _save_screenshot(self) -> None:
        """With a GUI, the screenshot it was asked for, of the view around the agent."""
        if self.overlay is not None and self._simulation.is_open:
            with sumo_errors("sumo-gui could not save the screenshot"):
                self.overlay.last_screenshot(self._pose)

    def _add_agent(self, net: HomeNet) -> None:
        simulation = self._simulation
        simulation.advance(int(round(self.config.warmup_s / self.config.step_length_s)))
        self._person.add(net.edge_id, self._index)
        simulation.advance(1)  # the person departs; only then may it be moved
        self._person.place(self._start, self._pose)
        self._vehicles.subscribe(AGENT_PERSON_ID, self.config.subscription_range_m)
        if self.overlay is not None:
            self.overlay.follow(self._start)
        simulation.step()
        simulation.start_clock()

    def _require_open(self) -> None:
        if not self._simulation.is_open:
            raise SimulationError("the SUMO world is not started (use it as a context manager)")

    # -- World ---------------------------------------------------------------------------

    @property
    def ground_map(self) -> SemanticMap:
        return self._ground_map

    @property
    def time_s(self) -> float:
        """Seconds since the agent appeared (SUMO's clock minus the warm-up)."""
        return self._simulation.episode_time_s

    @property
    def sumo_time_s(self) -> float:
        """SUMO's own clock (traffic lights and route files count from its 0)."""
        return self._simulation.sumo_time_s

    @property
    def dt_s(self) -> float:
        return self.config.step_length_s

    def step(self) -> None:
        """Integrate the command, move the person there, advance SUMO by one step."""
        self._require_open()
        pose = self._commanded_pose(self.config.step_length_s)
        self._place(pose)
        self.departures.release(pose)
        stepping = time.perf_counter()
        self._simulation.step()
        self._sumo_step_wall_s += time.perf_counter() - stepping
        self.departures.check_departed(pose)
        self._moved_to(pose)
        self._person.check_placement(pose)

    def _place(self, pose: Pose) -> None:
        """Put the person at ``pose``; keep the vehicles beside it in their lanes."""
        self._person.place(pose, self._pose)
        self._lane_hold.update(pose, self._person.road_lane)

    def nearby_obstacles(self, range_m: float) -> list[MovingObstacle]:
        """Vehicles whose footprint centre is within ``range_m`` of the agent."""
        self._require_open()
        if range_m > self.config.subscription_range_m:
            raise SimulationError(
                f"range_m {range_m} exceeds SumoConfig.subscription_range_m "
                f"{self.config.subscription_range_m}"
            )
        return within(self._vehicles.around(), self._pose, range_m)

    def pedestrian_signal_ahead(self) -> PedestrianSignal | None:
        """The light of the crossing the agent is on or heads into (None if unsignalled)."""
        self._require_open()
        found = self.crossing_ahead()
        signal = None if found is None else self.pedestrian_signal(found[0])
        return None if signal is None else signal.seen_from(found[1])

    def pedestrian_signal_at(self, x_m: float, y_m: float) -> PedestrianSignal | None:
        """The light of the crossing at a point (None: no crossing there, or unsignalled).

        The navigator asks about the point where its path enters a crosswalk: the agent's
        heading at the kerb need not point into the crossing it is about to take.
        """
        self._require_open()
        assert self._index is not None
        index = self._index.crossing_at(x_m, y_m)
        if index is None:
            return None
        signal = self.pedestrian_signal(self._index.geometry.crossing_ids[index])
        if signal is None:
            return None
        return signal.seen_from(math.hypot(x_m - self._pose.x_m, y_m - self._pose.y_m))

    # -- SUMO-specific reads -------------------------------------------------------------

    def pedestrian_signal(self, crossing_id: str) -> SignalState | None:
        """State of a crossing's pedestrian light (see ``TrafficLights.pedestrian_signal``)."""
        self._require_open()
        return self._lights.pedestrian_signal(crossing_id)

    def vehicle_routes(
        self, vehicle_ids: Sequence[str], horizon_s: float
    ) -> dict[str, VehicleRoute]:
        """Where each vehicle goes within ``horizon_s`` (see ``VehicleRoutes.routes``)."""
        self._require_open()
        return self._routes.routes(vehicle_ids, horizon_s)

    def signalled_crossings(self) -> tuple[str, ...]:
        return self._lights.signalled_crossings()

    def crossing_ahead(self) -> tuple[str, float] | None:
        """(crossing edge id, distance [m]) of the crossing under or ahead of the agent."""
        assert self._index is not None
        found = self._index.crossing_ahead(self._pose, self.config.signal_lookahead_m)
        return None if found is None else (self._index.geometry.crossing_ids[found[0]], found[1])

    def sumo_agent_position(self) -> tuple[float, float]:
        """Where SUMO has the person now (checked against the integrated pose)."""
        self._require_open()
        return self._person.position()

    def sumo_agent_lane(self) -> str:
        """The lane SUMO has mapped the person onto (the home lane off the road)."""
        self._require_open()
        return self._person.lane()

    def all_vehicles(self) -> list[MovingObstacle]:
        """Every vehicle in the simulation (slow: for checks only; see ``Vehicles.every``)."""
        self._require_open()
        return self._vehicles.every()

    def safety_report(self, near_miss_margin_m: float = 1.0) -> SafetyReport:
        """The agent's disc (``agent_radius_m``) against every vehicle in subscription range.

        SUMO's own person collisions are unreliable; this is the check to record each step.
        """
        config = SafetyConfig(self.config.agent_radius_m, near_miss_margin_m)
        obstacles = self.nearby_obstacles(self.config.subscription_range_m)
        return check_safety(self._pose.x_m, self._pose.y_m, obstacles, config)

    def vehicle_count(self) -> int:
        self._require_open()
        return self._vehicles.count()

    @property
    def step_timings_s(self) -> dict[str, float]:
        """Where :meth:`step` spent its time [s]: ``sumo_step``, SUMO's own step (the
        benchmark world, :class:`rcr_sumo.sim.sumo.benchmark.TimedSumoWorld`, splits the
        rest)."""
        return {"sumo_step": self._sumo_step_wall_s}
