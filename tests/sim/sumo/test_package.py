"""The bridge's modules that never call libsumo load without it (and so run without SUMO)."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import REPO_ROOT

PURE_MODULES = (
    "config", "traffic", "home_net", "streets", "street_index", "placement", "footprints",
    "vehicle_paths", "signal_phases",
)
PROBE = """
import importlib, sys
for name in {names!r}:
    importlib.import_module("rcr_sumo.sim.sumo." + name)
print("libsumo" in sys.modules)
"""


def test_the_pure_modules_do_not_load_libsumo():
    probe = subprocess.run(
        [sys.executable, "-c", PROBE.format(names=PURE_MODULES)],
        capture_output=True, text=True, cwd=REPO_ROOT, timeout=120,
    )
    assert probe.returncode == 0, probe.stderr
    assert probe.stdout.strip() == "False"

