"""The house rules, checked: stage layering, the one libsumo importer, README vs CI, and
tests that need nothing outside the repository."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from tests.conftest import REPO_ROOT

PACKAGE = REPO_ROOT / "rcr_sumo"

# Pipeline floors: a module may import its own room and rooms on lower floors only.
FLOORS = {
    "errors": -1,  # the exception family: below everything
    "sumo_tools": 0,
    "files": 0,  # atomic_write: every floor writes files
    "caches": 0,  # the cache root: maps, the SUMO bridge and the commands use it
    "maps": 1,
    "ltl": 1,
    "recording": 2,
    "regions": 2,
    "sim": 2,
    "analysis": 3,
    "planning": 3,
    "relaxation": 4,
    "navigation": 4,  # the navigator's parts (schedule, planner, tracker, guard)
    "navigator": 5,
    "scenario": 6,  # builds the navigator's configuration from its tables
    "evaluation": 7,
    "cli": 8,
    "__main__": 9,  # python -m rcr_sumo: the CLI itself
    "api": 9,  # the Python API (rcr_sumo.run, ...): reuses the commands' output checks
    "commands": 8,
}
SUMO_BRIDGE = PACKAGE / "sim" / "sumo"  # the SUMO bridge: the one package that imports libsumo
TESTS = REPO_ROOT / "tests"

# Ways a test could reach the ../shared folder next to the developers' checkout, which a
# user's clone never has: the relative path itself, or "shared" joined onto a path.
SHARED_REFERENCES = re.compile(
    r"""\.\.[/\\]shared"""  # ../shared, ..\shared
    r"""|/\s*["']shared["']"""  # parent / "shared"
    r"""|["']shared["']\s*/"""  # "shared" / "data"
    r"""|join\w*\([^)]*["']shared["']"""  # os.path.join(..., "shared"), .joinpath("shared")
)


def _room(path: Path) -> str:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return parts[0]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _modules():
    return [p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE]


def test_every_room_has_a_floor():
    rooms = {_room(p) for p in _modules()}
    assert rooms <= set(FLOORS), f"rooms without a floor: {rooms - set(FLOORS)}"


def test_stages_import_only_lower_stages():
    offences = []
    for path in _modules():
        room = _room(path)
        for name in _imports(path):
            if not name.startswith("rcr_sumo."):
                continue
            target = name.split(".")[1]
            if target in FLOORS and target != room and FLOORS[target] >= FLOORS[room]:
                offences.append(f"{path.relative_to(REPO_ROOT)} imports {name}")
    assert not offences, "\n".join(offences)


def test_only_the_sumo_bridge_imports_libsumo():
    importers = {
        path
        for path in _modules()
        if {"libsumo", "traci"} & {n.split(".")[0] for n in _imports(path)}
    }
    offenders = [str(p.relative_to(REPO_ROOT)) for p in importers if SUMO_BRIDGE not in p.parents]
    assert not offenders
    assert importers  # the bridge is there, under that name


def test_ci_runs_exactly_the_readme_test_command():
    readme = (REPO_ROOT / "README.md").read_text()
    match = re.search(r"<!-- test-command -->\s*```(?:sh|bash)?\n(.+?)\n```", readme, re.S)
    assert match, "README.md must show the test command after <!-- test-command -->"
    command = match.group(1).strip()
    ci_lines = [line.strip() for line in (REPO_ROOT / ".ci" / "run").read_text().splitlines()]
    assert command in ci_lines


def test_ci_requires_spin():
    """CI must run the spin comparison, not skip it: .ci/run exports the variable that turns
    a missing spin into failures (tests/ltl/test_spin.py)."""
    ci_lines = [line.strip() for line in (REPO_ROOT / ".ci" / "run").read_text().splitlines()]
    assert "export RCR_SUMO_REQUIRE_SPIN=1" in ci_lines


def _text_files_under(folder: Path):
    for path in sorted(folder.rglob("*")):
        if not path.is_file() or "__pycache__" in path.parts:
            continue
        try:
            yield path, path.read_text(encoding="utf-8")
        except UnicodeDecodeError:  # binary test data (.pbf, .gz): no paths in it
            continue


def test_no_test_reads_the_developers_shared_folder():
    """Every file a test needs is in the repository (tests/data/, nets/): a fresh clone passes."""
    offences = [
        f"{path.relative_to(REPO_ROOT)}:{text.count(chr(10), 0, match.start()) + 1}: "
        f"{match.group(0)!r}"
        for path, text in _text_files_under(TESTS)
        if path != Path(__file__).resolve()  # this file names the patterns it looks for
        for match in SHARED_REFERENCES.finditer(text)
    ]
    assert not offences, "\n".join(offences)


MAX_MODULE_LINES = 600  # issue 19: a module is one concern, small enough to read whole
MAX_CLASS_LINES = 250


def test_no_module_or_class_grows_past_its_size():
    too_big = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        name = path.relative_to(REPO_ROOT)
        if text.count("\n") > MAX_MODULE_LINES:
            too_big.append(f"{name}: {text.count(chr(10))} lines (at most {MAX_MODULE_LINES})")
        for node in ast.walk(ast.parse(text)):
            lines = getattr(node, "end_lineno", 0) - getattr(node, "lineno", 0) + 1
            if isinstance(node, ast.ClassDef) and lines > MAX_CLASS_LINES:
                too_big.append(f"{name}: class {node.name} {lines} lines ({MAX_CLASS_LINES})")
    assert not too_big, "split these:\n" + "\n".join(too_big)
