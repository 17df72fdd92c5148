"""How SUMO runs and how the agent appears in it, and the command line that starts it.

No libsumo here: a scenario's settings are read and checked without loading SUMO.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import (
    require,
    require_arguments,
    require_integer,
    require_non_negative,
    require_one_of,
    require_positive,
)
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sumo_tools import binary

# SUMO's standard outputs a scenario may ask for: name -> (sumo option, file name's end)
SUMO_OUTPUTS = {
    "fcd": ("--fcd-output", "fcd.xml"),
    "tripinfo": ("--tripinfo-output", "tripinfo.xml"),
    "emissions": ("--emission-output", "emissions.xml"),
    "summary": ("--summary-output", "summary.xml"),
}
PEDESTRIAN_MODELS = ("striping", "nonInteracting", "jupedsim")
COLLISION_ACTIONS = ("none", "warn", "teleport", "remove")  # SUMO's --collision.action


@dataclass(frozen=True)
class SumoConfig:
    """How SUMO runs and how the agent appears in it."""

    step_length_s: float = 0.1
    seed: int = 0
    agent_radius_m: float = 0.3
    # vehicles are gathered by SUMO within this range of the agent (nearby_obstacles may
    # ask for less, never more)
    subscription_range_m: float = 60.0
    # a crossing counts as "ahead" while the agent is on it or it starts within this
    # distance along the agent's heading
    signal_lookahead_m: float = 5.0
    # traffic runs this long before the agent appears, so the town is not empty at t=0
    warmup_s: float = 0.0
    pedestrian_model: str = "striping"  # nonInteracting ignores moveToXY; jupedsim crashed
    collision_action: str = "warn"  # SUMO's own reports are unreliable: see safety.py
    # SUMO must place the person within this distance of the commanded position
    placement_tolerance_m: float = 0.05
    # while the agent is on a road lane, vehicles on the other lanes of its edge within this
    # range that have not passed it change no lanes (sim/sumo/lane_hold.py); 0: off
    lane_change_hold_m: float = 50.0
    # a vehicle SUMO inserts within this gap of the agent's disc is taken out again and put
    # back once the agent is this far from its spot (SUMO's insertion sees only persons on
    # the insertion lane; sim/sumo/departure_hold.py); 0: off
    departure_hold_m: float = 1.0
    # SUMO sees the person this much wider on each side than its disc (see sim/sumo/person.py)
    agent_lateral_margin_m: float = 0.3
    # SUMO's own outputs into the episode's folder, as EPISODE.fcd.xml, ...: any of "fcd"
    # (every vehicle and person each step: large), "tripinfo", "emissions", "summary"
    outputs: tuple[str, ...] = ()
    # more sumo options, after rcr-sumo's own (e.g. "--device.fcd.period", "1")
    extra_args: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        require_positive(
            self, "step_length_s", "agent_radius_m", "subscription_range_m", "placement_tolerance_m"
        )
        require_non_negative(
            self, "signal_lookahead_m", "agent_lateral_margin_m", "warmup_s", "departure_hold_m"
        )
        within = f"within 0 and subscription_range_m ({self.subscription_range_m})"
        hold_m = self.lane_change_hold_m
        require(self, "lane_change_hold_m", 0 <= hold_m <= self.subscription_range_m, within)
        require_one_of(self, "pedestrian_model", PEDESTRIAN_MODELS)
        require_one_of(self, "collision_action", COLLISION_ACTIONS)
        require_integer(self, "seed")
        require_arguments(self, "extra_args")
        unknown = [name for name in self.outputs if name not in SUMO_OUTPUTS]
        known = ", ".join(SUMO_OUTPUTS)
        not_one = f" ({unknown[0]!r} is not one)" if unknown else ""
        require(self, "outputs", not unknown, f"a list of SUMO outputs out of {known}{not_one}")
        twice = len(set(self.outputs)) != len(self.outputs)
        require(self, "outputs", not twice, "a list that names each output once")


def sumo_command(
    net_path: Path, traffic: TrafficFiles, config: SumoConfig, outputs_prefix: Path | None = None
) -> list[str]:
    """The argument list ``libsumo.start`` gets (no shell; :mod:`.gui` makes it sumo-gui's).

    ``config.outputs`` are written to ``outputs_prefix`` + ``.fcd.xml`` and so on (None:
    none are written, e.g. in the benchmarks)."""
    args = [str(binary("sumo"))]
    if traffic.sumocfg is not None:
        args += ["-c", str(traffic.sumocfg)]  # given first: the options below override it
    args += ["-n", str(net_path)]
    if traffic.route_paths:
        args += ["-r", ",".join(str(p) for p in traffic.route_paths)]
    args += [
        "--step-length", f"{config.step_length_s:g}",
        "--seed", str(config.seed),
        "--pedestrian.model", config.pedestrian_model,
        "--collision.action", config.collision_action,
        "--no-step-log", "true",
        "--no-warnings", "true",  # e.g. "entered crossing without registering approach"
        "--duration-log.disable", "true",
    ]
    if outputs_prefix is not None:
        for name in config.outputs:
            option, ending = SUMO_OUTPUTS[name]
            args += [option, f"{outputs_prefix}.{ending}"]
    return [*args, *config.extra_args]
