"""Shared test fixtures: where the repository, the shipped nets and the test data are.

Every file a test reads is inside the repository (a user's clone has nothing beside it)."""

from __future__ import annotations

from pathlib import Path

from rcr_sumo.maps.nets import NetFiles, resolve_net

REPO_ROOT = Path(__file__).resolve().parents[1]
NETS_DIR = REPO_ROOT / "nets"
TEST_DATA_DIR = REPO_ROOT / "tests" / "data"  # its README gives each file's source and license

# The maps rcr-sumo ships (nets/README.md): every one must pass the map tests.
SHIPPED_NETS = ("grid", "village", "downtown", "town10hd")


def shipped_net_files(name: str) -> NetFiles:
    """The files of a shipped net; a missing shipped net fails the test, never skips it."""
    return resolve_net(NETS_DIR / name)


def shipped_source(name: str, file_name: str) -> Path:
    """A file a shipped net was built from (``nets/NAME/source/``), reused as test input."""
    return NETS_DIR / name / "source" / file_name
