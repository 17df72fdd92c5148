"""Shared test fixtures: where the repository, the shipped nets and ../shared are."""

from __future__ import annotations

from pathlib import Path

import pytest

from rcr_sumo.maps.nets import NetFiles, resolve_net

REPO_ROOT = Path(__file__).resolve().parents[1]
NETS_DIR = REPO_ROOT / "nets"
SHARED_DIR = REPO_ROOT.parent / "shared"

# The maps rcr-sumo ships (nets/README.md): every one must pass the map tests.
SHIPPED_NETS = ("grid", "village", "downtown", "town10hd")


def shipped_net_files(name: str) -> NetFiles:
    """The files of a shipped net; a missing shipped net fails the test, never skips it."""
    return resolve_net(NETS_DIR / name)


@pytest.fixture
def shared_dir() -> Path:
    if not SHARED_DIR.is_dir():
        pytest.fail(f"../shared not found next to the repository ({SHARED_DIR})")
    return SHARED_DIR
