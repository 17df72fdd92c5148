"""The ``rcr-sumo`` command's start: light to build, every command listed, ``python -m``."""

from __future__ import annotations

import subprocess
import sys

from rcr_sumo import __version__
from rcr_sumo.cli import COMMANDS
from tests.conftest import REPO_ROOT

HEAVY_MODULES = ("libsumo", "pandas", "scipy", "matplotlib")

# Build the parser and parse a whole command line (without running it), then name the
# heavy modules that got imported on the way.
PROBE = """
import sys
from rcr_sumo.cli import build_parser
build_parser().parse_args({argv!r})
print(" ".join(sorted(m for m in {heavy!r} if m in sys.modules)))
"""


def _python(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True, cwd=REPO_ROOT, timeout=120
    )


def test_building_the_parser_imports_no_heavy_module():
    for argv in (
        ["ltl2ba", "F goal"],
        ["run", "scenarios/downtown.toml"],
        ["eval", "scenarios/downtown.toml"],
        ["analyze", "out"],
        ["map", "nets/grid"],
    ):
        probe = _python("-c", PROBE.format(argv=argv, heavy=HEAVY_MODULES))
        assert probe.returncode == 0, probe.stderr
        assert probe.stdout.strip() == "", f"{argv}: imported {probe.stdout.strip()}"


def test_python_m_rcr_sumo_prints_the_version():
    result = _python("-m", "rcr_sumo", "--version")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"rcr-sumo {__version__}"


def test_help_lists_every_command_and_a_command_its_options():
    listing = _python("-m", "rcr_sumo", "--help")
    assert listing.returncode == 0, listing.stderr
    for name in COMMANDS:
        assert f"    {name} " in listing.stdout, name
    options = _python("-m", "rcr_sumo", "run", "--help")
    assert options.returncode == 0, options.stderr
    for option in ("--output DIR", "--episode N", "--method", "reactive", "--timeout S"):
        assert option in options.stdout, option


def test_a_command_still_runs_after_the_lazy_imports():
    result = _python("-m", "rcr_sumo", "ltl2ba", "F goal & G !road")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("HOA: v1")
    bad = _python("-m", "rcr_sumo", "ltl2ba", "F (goal")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
