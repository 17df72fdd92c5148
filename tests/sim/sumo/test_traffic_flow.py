"""The shipped scenarios' demand is one their nets carry (rcr_sumo.sim.sumo.traffic_flow):
SUMO alone, no agent, read window by window."""

from __future__ import annotations

import pytest

from rcr_sumo.scenario.load import load_scenario
from rcr_sumo.sim.sumo.traffic import random_traffic
from rcr_sumo.sim.sumo.traffic_flow import FlowWindow, flow_windows, traffic_flow
from tests.conftest import NETS_DIR

pytestmark = pytest.mark.sumo

SCENARIOS = NETS_DIR.parent / "scenarios"


def _summary(steps: list[tuple[float, int, int, int, int, float, int, int]]) -> str:
    """A summary output of steps (time, inserted, arrived, running, halting, mean speed,
    waiting, teleports), as SUMO writes it (attributes it also writes are left out)."""
    rows = "".join(
        f'<step time="{t:.2f}" inserted="{i}" arrived="{a}" running="{r}" halting="{h}" '
        f'meanSpeed="{v}" waiting="{w}" teleports="{tp}"/>'
        for t, i, a, r, h, v, w, tp in steps
    )
    return f"<summary>{rows}</summary>"


def test_windows_count_what_came_and_went_in_each(tmp_path):
    path = tmp_path / "summary.xml"
    path.write_text(_summary([
        (0.0, 1, 0, 1, 0, 10.0, 0, 0),
        (5.0, 4, 1, 3, 1, 6.0, 0, 0),  # window 0-10: 4 in, 1 out
        (10.0, 6, 5, 1, 1, 2.0, 2, 0),
        (15.0, 10, 6, 4, 3, 4.0, 3, 1),  # window 10-20: 6 in, 5 out, one teleport
    ]))
    first, second = flow_windows(path, window_s=10.0)
    assert first == FlowWindow(0.0, 10.0, 4, 1, 2.0, 0.25, 8.0, 0, 0)
    assert second == FlowWindow(10.0, 20.0, 6, 5, 2.5, 0.8, 3.0, 3, 1)
    assert not first.carried  # a quarter of what came left
    assert not second.carried  # 5 of 6 left, but a vehicle was stuck for 300 s
    assert FlowWindow(0.0, 10.0, 10, 8, 5.0, 0.3, 5.0, 0, 0).carried


def _last_window(name: str, folder, duration_s: float | None = None) -> FlowWindow:
    """The last 150 s window of the scenario's traffic, alone, over its episode's time."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    routes = random_traffic(scenario.net.net_path, folder, scenario.traffic.random)
    windows = traffic_flow(
        scenario.net.net_path, routes.route_paths, duration_s or scenario.time_limit_s,
        scenario.step_length_s,
    )
    return windows[-1]


@pytest.mark.slow
@pytest.mark.parametrize("town", ["downtown", "village"])
def test_the_shipped_demand_flows_to_the_episode_s_end(town, cache_dir):
    last = _last_window(town, cache_dir)
    assert last.to_s == 600.0
    assert last.carried and last.halting_share < 0.7, last


@pytest.mark.slow
def test_a_car_a_second_jams_the_village(cache_dir):
    # the demand of the experiments before it was measured: by 300-450 s seven in ten
    # vehicles stand and fewer than half as many leave as come
    jammed = _last_window("village-jammed", cache_dir, duration_s=450.0)
    flowing = _last_window("village", cache_dir, duration_s=450.0)
    assert jammed.halting_share > 0.7 and jammed.arrived < 0.5 * jammed.inserted, jammed
    assert jammed.running > 4 * flowing.running
