"""Builds small episode logs for the recording and analysis tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from rcr_sumo.recording.records import Outcome, StepRecord

SCENARIO = {"scenario": {"format": 1, "name": "test", "net": "grid"}, "traffic": {"kind": "none"}}
STEP_DT_S = 0.1


def episode_info(
    episode_id: str = "e0",
    map_name: str = "grid",
    method: str = "reactive",
    seed: int = 0,
    episode: int | None = None,
) -> dict:
    info = {"episode_id": episode_id, "map": map_name, "method": method, "seed": seed}
    return info if episode is None else info | {"episode": episode}


def small_map() -> SemanticMap:
    labels = np.full((6, 8), Label.SIDEWALK, dtype=np.uint8)
    labels[2:4, :] = Label.ROAD
    labels[2:4, 3] = Label.CROSSWALK
    labels[5, 6:] = Label.GRASS
    labels[0, 0] = Label.UNKNOWN
    return SemanticMap(labels, 0.5, (10.0, -4.0))


def result_dict(
    success: bool = True,
    road_m: float = 1.5,
    crosswalk_m: float = 2.0,
    grass_m: float = 0.0,
    **extra,
) -> dict:
    return {
        "outcome": Outcome.GOAL_REACHED if success else Outcome.TIME_LIMIT,
        "success": success,
        "reason": "goal reached" if success else "time limit 300 s",
        "time_s": 12.5,
        "path_length_m": 20.0,
        "distance_m": {
            "road": road_m,
            "crosswalk": crosswalk_m,
            "grass": grass_m,
            "sidewalk": 16.5,
        },
        "relaxations": 1,
        "collisions": 0,
        "near_misses": 2,
        "min_vehicle_distance_m": 1.7,
        "constrained_classes": ["road", "crosswalk", "grass"],  # the sidewalks-only task's
        **extra,
    }


def decision(chosen: str = "road_3") -> dict:
    return {
        "method": "reactive",
        "chosen_region": chosen,
        "d_robot_m": np.inf,
        "d_min_m": 30.0,
        "candidates": [
            {
                "region": "road_3",
                "label": Label.ROAD,
                "centre_xy_m": np.array([12.0, -2.5]),
                "s_d": np.float32(0.9),
                "s_c": 0.2,
                "s_s": 3.7,
                "chosen": chosen == "road_3",
            },
            {
                "region": "crosswalk_1",
                "label": "crosswalk",
                "centre_xy_m": (11.75, -2.75),
                "s_d": 0.8,
                "s_c": 0.59,
                "s_s": 3.7,
                "chosen": chosen == "crosswalk_1",
            },
        ],
    }


def write_steps(
    recorder: EpisodeRecorder, n_steps: int, start: int = 0, n_vehicles: int = 3
) -> None:
    for i in range(start, start + n_steps):
        t_s = i * STEP_DT_S
        x_m, y_m, yaw = 10.0 + 0.1 * i, -3.0, 0.05 * i
        recorder.pose(t_s, x_m, y_m, yaw)
        recorder.step(
            StepRecord(
                step=i,
                t_s=t_s,
                x_m=x_m,
                y_m=y_m,
                yaw_rad=yaw,
                speed_mps=1.0,
                v_mps=1.2,
                omega_radps=0.05,
                label=Label.SIDEWALK if i % 2 else "road",
                nearest_vehicle_m=None if i % 3 == 0 else 5.0,
                waiting={3: "red signal", 5: "vehicle approaching", 6: "vehicle approaching"}.get(
                    i, ""
                ),
                escape={9: "step back", 10: "step back", 11: "hurry", 14: "hurry"}.get(i, ""),
                to_goal_m=round(30.0 - x_m, 3),  # the goal at (30, -3)
            )
        )
        recorder.vehicles(
            t_s,
            [
                {
                    "id": f"veh{k}",
                    "x_m": 20.0 + k,
                    "y_m": -2.0,
                    "yaw_rad": 0.0,
                    "length_m": 4.5,
                    "width_m": 1.8,
                }
                for k in range(n_vehicles)
            ],
        )


def write_full_log(
    path: Path,
    *,
    episode: dict | None = None,
    scenario: dict | None = None,
    n_steps: int = 20,
    with_result: bool = True,
    result: dict | None = None,
    **recorder_options,
) -> Path:
    """A log with every message type; returns the final path."""
    with EpisodeRecorder(
        path, scenario or SCENARIO, episode or episode_info(), **recorder_options
    ) as rec:
        rec.semantic_map(0.0, small_map())
        rec.task(0.0, "F goal & G(!road & !crosswalk & !grass)", "start")
        rec.plan(0.0, ["sidewalk_0", "goal_1"], 25.0, [(10.0, -3.0), (12.0, -3.0)], "start")
        rec.log(0.0, "info", "episode starts")
        write_steps(rec, n_steps // 2)
        rec.relaxation(1.0, decision())
        rec.relaxed_regions(
            1.0,
            [
                {
                    "region": "road_3",
                    "label": "road",
                    "cells_xy_m": [(12.25, -2.75), (12.75, -2.75)],
                    "cell_size_m": 0.5,
                },
                {
                    "region": "crosswalk_1",
                    "label": "crosswalk",
                    "polygon_xy_m": [(11.5, -3.0), (12.0, -3.0), (12.0, -2.0)],
                },
            ],
        )
        rec.task(1.0, "F goal & G(!(road & !road_3) & !crosswalk & !grass)", "relaxed road_3")
        rec.plan(1.0, ["sidewalk_0", "road_3", "goal_1"], float("inf"), None, "relaxed")
        write_steps(rec, n_steps - n_steps // 2, start=n_steps // 2)
        if with_result:
            rec.result(n_steps * STEP_DT_S, result or result_dict())
    return rec.path
