"""SumoConfig's checks and the command line SUMO starts with."""

from __future__ import annotations

from pathlib import Path

import pytest

from rcr_sumo.errors import ConfigError
from rcr_sumo.sim.sumo.config import SumoConfig, sumo_command
from rcr_sumo.sim.sumo.traffic import TrafficFiles


def test_sumo_config_refuses_what_the_bridge_cannot_run():
    with pytest.raises(ConfigError, match="step_length_s"):
        SumoConfig(step_length_s=0.0)
    with pytest.raises(ConfigError, match="pedestrian_model = 'nonsense': must be one of"):
        SumoConfig(pedestrian_model="nonsense")
    # vehicles are held in their lanes only where the subscription sees them
    with pytest.raises(ConfigError, match="lane_change_hold_m"):
        SumoConfig(subscription_range_m=40.0, lane_change_hold_m=50.0)
    assert SumoConfig(lane_change_hold_m=0.0).lane_change_hold_m == 0.0  # 0: no hold


@pytest.mark.sumo
def test_the_command_line_puts_a_users_sumocfg_first_and_extra_arguments_last(tmp_path):
    mine = tmp_path / "mine.sumocfg"
    mine.write_text("<configuration/>")
    routes = tmp_path / "a.rou.xml"
    routes.write_text("<routes/>")
    config = SumoConfig(step_length_s=0.2, seed=4, extra_args=("--begin", "5"))
    command = sumo_command(Path("derived.net.xml.gz"), TrafficFiles((routes,), mine), config)
    assert Path(command[0]).name == "sumo"
    assert command[1:3] == ["-c", str(mine)]  # first: every option after it overrides the file

    def value(option: str) -> str:
        return command[command.index(option) + 1]

    assert value("-n") == "derived.net.xml.gz"  # the derived net, not the sumocfg's own
    assert value("-r") == str(routes)
    assert (value("--step-length"), value("--seed")) == ("0.2", "4")
    assert command[-2:] == ["--begin", "5"]
