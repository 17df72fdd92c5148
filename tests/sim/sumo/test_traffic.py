"""Random traffic: reproducible from its seed, cached by settings, the user's files accepted."""

from __future__ import annotations

import re

import pytest

from rcr_sumo.errors import ConfigError, InputError
from rcr_sumo.sim.sumo.traffic import (
    TrafficConfig,
    TrafficFiles,
    random_traffic,
    user_traffic,
    vehicle_count,
)
from tests.conftest import NETS_DIR

pytestmark = pytest.mark.sumo

GRID_NET = NETS_DIR / "grid" / "grid.net.xml.gz"


def _vehicles(path) -> list[str]:
    """The route file without its generator comments (they hold a timestamp)."""
    text = re.sub(r"<!--.*?-->", "", path.read_text(), flags=re.S)
    return [line.strip() for line in text.splitlines() if line.strip()]


def test_same_seed_same_traffic_other_seed_other_traffic(tmp_path):
    config = TrafficConfig(seed=5, period_s=2.0, end_s=200)
    first = random_traffic(GRID_NET, tmp_path / "a", config)
    second = random_traffic(GRID_NET, tmp_path / "b", config)
    other = random_traffic(GRID_NET, tmp_path / "c", TrafficConfig(seed=6, period_s=2.0, end_s=200))
    assert _vehicles(first.route_paths[0]) == _vehicles(second.route_paths[0])
    assert _vehicles(first.route_paths[0]) != _vehicles(other.route_paths[0])
    # one vehicle every 2 s for 200 s, less the few --validate could not route
    assert 80 <= vehicle_count(first.route_paths[0]) <= 100
    # only the routes are left behind
    assert [p.name for p in (tmp_path / "a").iterdir()] == [first.route_paths[0].name]


def test_generated_traffic_is_reused_for_the_same_settings_only(tmp_path):
    config = TrafficConfig(seed=1, period_s=5.0, end_s=100)
    first = random_traffic(GRID_NET, tmp_path, config)
    stamp = first.route_paths[0].stat().st_mtime_ns
    again = random_traffic(GRID_NET, tmp_path, config)
    assert again == first and again.route_paths[0].stat().st_mtime_ns == stamp
    denser = random_traffic(GRID_NET, tmp_path, TrafficConfig(seed=1, period_s=2.5, end_s=100))
    assert denser.route_paths != first.route_paths
    assert vehicle_count(denser.route_paths[0]) > vehicle_count(first.route_paths[0])


def test_user_traffic_files(tmp_path):
    routes = tmp_path / "mine.rou.xml"
    routes.write_text("<routes/>\n")
    config = tmp_path / "mine.sumocfg"
    config.write_text("<configuration/>\n")
    assert user_traffic(routes) == TrafficFiles(route_paths=(routes,))
    assert user_traffic(config) == TrafficFiles(sumocfg=config)
    with pytest.raises(InputError, match="does not exist"):
        user_traffic(tmp_path / "missing.rou.xml")
    other = tmp_path / "notes.txt"
    other.write_text("hello")
    with pytest.raises(InputError, match="route file"):
        user_traffic(other)


def test_config_is_validated(tmp_path):
    for bad in ({"period_s": 0}, {"seed": -1}, {"begin_s": 10, "end_s": 5}, {"fringe_factor": 0.5},
                {"vehicle_class": "car; rm"}):
        with pytest.raises(ConfigError, match=rf"TrafficConfig\.({'|'.join(bad)}) = "):
            TrafficConfig(**bad)
    with pytest.raises(InputError, match="does not exist"):
        random_traffic(tmp_path / "none.net.xml", tmp_path, TrafficConfig())
