"""A relaxation policy of the user's own: loaded by name, held to what it may answer.

The mistakes in naming one are the CLI's tests (tests/test_user_errors.py); a real episode
with the example policy is tests/test_api.py's.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from rcr_sumo.errors import ConfigError, PlanningError
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.relaxation.plugins import PluginMethod, is_plugin_name, load_policy_class
from rcr_sumo.relaxation.scores import Candidate
from tests.conftest import REPO_ROOT

EXAMPLE = "nearest_crosswalk_policy:NearestCrosswalk"
CANDIDATES = (
    Candidate("grass_1", "grass", (10.0, 0.0)),  # on the straight way, but grass
    Candidate("crosswalk_far", "crosswalk", (50.0, 40.0)),
    Candidate("crosswalk_near", "crosswalk", (20.0, 5.0)),
)


@pytest.fixture
def examples_on_path(monkeypatch):
    monkeypatch.syspath_prepend(str(REPO_ROOT / "docs" / "examples"))


class _Table:
    """Stands in for the relaxation policy: its candidate table, by row."""

    def __init__(self, candidates):
        self.candidates = candidates

    def candidate(self, row: int) -> Candidate:
        return self.candidates[row]


def _context():
    return SimpleNamespace(agent_xy_m=(0.0, 0.0), goal_xy_m=(40.0, 0.0))


def test_the_example_policy_relaxes_the_crosswalk_on_the_shortest_way(examples_on_path):
    config = RelaxationConfig(method=EXAMPLE)
    assert not config.uses_scores and is_plugin_name(config.method)
    method = PluginMethod.for_config(config)
    chosen, considered = method.choose(_Table(CANDIDATES), _context(), [0, 1, 2], 80.0)
    assert chosen == CANDIDATES[2] and considered == []
    assert method.choose(_Table(CANDIDATES[:1]), _context(), [0], 80.0)[0] is None  # grass only


def test_a_policy_answering_with_no_candidate_it_was_shown_is_refused(examples_on_path):
    policy_class = load_policy_class(EXAMPLE)
    method = PluginMethod(EXAMPLE, policy_class(RelaxationConfig()))
    shown = _Table(CANDIDATES[:2])  # the near crosswalk is not among them...
    method.policy.choose = lambda context, candidates: CANDIDATES[2]  # ...but it answers it
    with pytest.raises(PlanningError, match="none of the candidates it was given"):
        method.choose(shown, _context(), [0, 1], 80.0)


def test_built_in_names_are_no_plugins():
    assert not is_plugin_name("reactive")
    assert is_plugin_name("a.b:C")
    with pytest.raises(ConfigError, match="RelaxationConfig.method = 3: must be one of reactive"):
        RelaxationConfig(method=3)  # not a name at all: refused as any unknown method
