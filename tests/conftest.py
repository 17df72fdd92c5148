"""Shared test fixtures: where the repository, the shipped nets and the test data are.

Every file a test reads is inside the repository (a user's clone has nothing beside it),
and every cache a test builds goes to a folder of the test session, never the user's own
cache folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from rcr_sumo.caches import CACHE_DIR_ENV
from rcr_sumo.maps.nets import NetFiles, resolve_net

REPO_ROOT = Path(__file__).resolve().parents[1]
NETS_DIR = REPO_ROOT / "nets"
TEST_DATA_DIR = REPO_ROOT / "tests" / "data"  # its README gives each file's source and license

# The maps rcr-sumo ships (nets/README.md): every one must pass the map tests.
SHIPPED_NETS = ("grid", "village", "downtown", "town10hd", "heidelberg")


def shipped_net_files(name: str) -> NetFiles:
    """The files of a shipped net; a missing shipped net fails the test, never skips it."""
    return resolve_net(NETS_DIR / name)


def shipped_source(name: str, file_name: str) -> Path:
    """A file a shipped net was built from (``nets/NAME/source/``), reused as test input."""
    return NETS_DIR / name / "source" / file_name


@pytest.fixture(scope="session", autouse=True)
def session_cache_root(tmp_path_factory) -> Path:
    """The cache root of this test session (rcr_sumo.caches), set in the environment, so
    the episode workers and CLI runs the tests start use it too."""
    root = tmp_path_factory.mktemp("rcr-sumo-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_DIR_ENV, str(root))
        yield root
