"""Fixtures of the SUMO bridge's tests: a cache, traffic on grid, nets built for a test."""

from __future__ import annotations

from pathlib import Path

import pytest

from rcr_sumo.sim.sumo.traffic import TrafficConfig, TrafficFiles, random_traffic
from rcr_sumo.sumo_tools import run_program
from tests.sim.sumo.helpers import GRID_NET, plain_net


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("sumo-cache")


@pytest.fixture(scope="session")
def grid_traffic(cache_dir) -> TrafficFiles:
    return random_traffic(GRID_NET, cache_dir, TrafficConfig(seed=3, period_s=1.0, end_s=400))


@pytest.fixture(scope="session")
def merge_net(tmp_path_factory) -> Path:
    """200 m of road with two car lanes (e1_1, e1_2) beside a sidewalk, then one car lane:
    a car on e1_2 must change into e1_1 before the end. Built with a connection file, so
    netconvert's header comment names one ("<connection-files value=...>")."""
    sidewalk = '<lane index="0" allow="pedestrian" width="2"/>'
    car = '<lane index="{}" allow="passenger"/>'
    return plain_net(
        tmp_path_factory.mktemp("merge-net"),
        '<node id="n0" x="0" y="0"/><node id="n1" x="200" y="0"/><node id="n2" x="300" y="0"/>',
        f'<edge id="e1" from="n0" to="n1" numLanes="3" speed="13.9">{sidewalk}'
        f"{car.format(1)}{car.format(2)}</edge>"
        f'<edge id="e2" from="n1" to="n2" numLanes="2" speed="13.9">{sidewalk}{car.format(1)}'
        "</edge>",
        '<connection from="e1" to="e2" fromLane="0" toLane="0"/>'
        '<connection from="e1" to="e2" fromLane="1" toLane="1"/>',
    )


@pytest.fixture(scope="session")
def signal_net(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("tls-net")
    net = folder / "tls.net.xml.gz"
    run_program(
        ["netgenerate", "--grid", "--grid.number", "3", "--grid.length", "100", "-L", "1",
         "--sidewalks.guess", "--crossings.guess", "--walkingareas", "--tls.guess",
         "--tls.guess.threshold", "0", "--seed", "1", "-o", net],
        what="building a grid with traffic lights",
    )
    return net
