"""Benchmark modes of the SUMO bridge: the same traffic without the agent, and a world that
splits its step time. For ``tools/bench_sumo.py`` and ``tools/bench_episode.py``; episodes
do not use this module.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rcr_sumo.caches import cache_root
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.config import SumoConfig, sumo_command
from rcr_sumo.sim.sumo.home_net import home_net
from rcr_sumo.sim.sumo.simulation import Simulation
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sim.sumo.world import SumoWorld


@dataclass(frozen=True)
class TrafficOnlyRun:
    """SUMO stepping the same traffic without the agent: the bridge's reference cost."""

    steps: int
    wall_s: float  # the stepping loop only
    cpu_s: float  # the same loop's CPU time (less disturbed by other processes)
    start_s: float  # libsumo.start + warm-up
    mean_vehicles: float
    max_vehicles: int


def run_traffic_only(
    net_path: str | Path,
    traffic: TrafficFiles,
    duration_s: float,
    config: SumoConfig = SumoConfig(),  # noqa: B008 (frozen: one shared default is safe)
    cache_dir: str | Path | None = None,
) -> TrafficOnlyRun:
    """Step ``traffic`` on the derived net for ``duration_s`` after the warm-up, no agent.

    Same net, options and warm-up as :class:`SumoWorld`, so the difference in wall time is
    what moving and reading the agent costs. One simulation per process applies here too.
    """
    net_path = Path(net_path)
    net = home_net(net_path, cache_root(cache_dir))
    simulation = Simulation()
    started = time.perf_counter()
    simulation.start(sumo_command(net.path, traffic, config))
    try:
        warmup_steps = int(round(config.warmup_s / config.step_length_s))
        simulation.advance(warmup_steps + 2)  # the world's two steps to add the agent
        start_s = time.perf_counter() - started
        steps = int(round(duration_s / config.step_length_s))
        counts = []
        started, started_cpu = time.perf_counter(), time.process_time()
        for step in range(steps):
            simulation.api.simulationStep()
            if step % 10 == 0:
                counts.append(simulation.api.vehicle.getIDCount())
        wall_s = time.perf_counter() - started
        cpu_s = time.process_time() - started_cpu
    finally:
        simulation.close()
    return TrafficOnlyRun(
        steps, wall_s, cpu_s, start_s, float(np.mean(counts)), int(max(counts))
    )


class TimedSumoWorld(SumoWorld):
    """A :class:`SumoWorld` that also times, per step, placing the person (the mode choice,
    ``moveToXY`` and the lane-change hold) and the rest (integration, placement check)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._step_wall_s = 0.0
        self._place_wall_s = 0.0

    def step(self) -> None:
        began = time.perf_counter()
        super().step()
        self._step_wall_s += time.perf_counter() - began

    def _place(self, pose: Pose) -> None:
        began = time.perf_counter()
        super()._place(pose)
        self._place_wall_s += time.perf_counter() - began

    @property
    def step_timings_s(self) -> dict[str, float]:
        """[s] in SUMO's own step, placing the person, and the rest of :meth:`step`."""
        sumo_s = super().step_timings_s["sumo_step"]
        other_s = self._step_wall_s - sumo_s - self._place_wall_s
        return {"sumo_step": sumo_s, "place": self._place_wall_s, "other": other_s}
