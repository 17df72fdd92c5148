"""Every user mistake is one line on stderr and exit code 2, before any work or worker starts.

CLI-level: each case calls ``rcr_sumo.cli.main`` on the shipped grid and its grid-cross
scenario, so the map-dependent checks run against a real (small, cached) semantic map.
"""

from __future__ import annotations

import gzip
import os
import re
import sys
from pathlib import Path

import pytest

from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.errors import ScenarioError
from rcr_sumo.evaluation import episode as episode_module
from rcr_sumo.evaluation.batch import batch_jobs, run_local
from rcr_sumo.scenario import load_scenario
from tests.conftest import NETS_DIR, REPO_ROOT
from tests.recording import logmaker

GRID_CROSS = REPO_ROOT / "scenarios" / "grid-cross.toml"
START = "start_xy_m = [40.0, 95.8]"  # grid-cross's start, on a sidewalk


def _one_error_line(capsys, command: str) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"rcr-sumo {command}: error: "), err
    return lines[0]


def _scenario(tmp_path: Path, old: str = START, new: str = START, net: Path | None = None):
    """grid-cross with one change, its net and output made absolute for a tmp folder."""
    text = GRID_CROSS.read_text()
    assert old in text
    text = text.replace(old, new)
    text = text.replace('net = "../nets/grid"', f'net = "{net or NETS_DIR / "grid"}"')
    text = text.replace('output = "../out/grid-cross"', 'output = "out"')
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


@pytest.fixture
def no_worker(monkeypatch):
    """Fail the test if an episode worker is started: the mistakes must be found before."""

    def refuse(*args, **kwargs):
        raise AssertionError("an episode worker was started")

    # run's command imports these when it runs (the CLI stays quick): patched at the source
    monkeypatch.setattr("rcr_sumo.evaluation.episode.run_episode_isolated", refuse)
    monkeypatch.setattr("rcr_sumo.evaluation.episode.run_episode", refuse)
    monkeypatch.setattr("rcr_sumo.evaluation.batch.run_episode_retrying", refuse)


def _logs(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for i, method in enumerate(("zero", "full")):
        logmaker.write_full_log(
            folder / f"ep{i}",
            episode=logmaker.episode_info(f"e{i}", "grid", method, 7, episode=0),
            result=logmaker.result_dict(),
        )
    return folder


# --- output paths that cannot be written ----------------------------------------------------
def _commands_writing_to(target: Path, tmp_path: Path) -> dict[str, list[str]]:
    logs = str(_logs(tmp_path / "logs"))
    scenario = str(_scenario(tmp_path))
    return {
        "convert": ["convert", "--grid", "-o", str(target)],
        "map": ["map", str(NETS_DIR / "grid"), "-o", str(target / "m.png")],
        "map --save-map": [
            "map", str(NETS_DIR / "grid"), "-o", str(tmp_path / "m.png"),
            "--save-map", str(target / "m.npz"),
        ],
        "run": ["run", scenario, "--output", str(target)],
        "eval": ["eval", scenario, "--methods", "zero", "--episodes", "1", "--output", str(target)],
        "analyze --csv": ["analyze", logs, "--csv", str(target)],
        "analyze --plots": ["analyze", logs, "--plots", str(target)],
    }


COMMANDS = ("convert", "map", "map --save-map", "run", "eval", "analyze --csv", "analyze --plots")


@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_under_a_regular_file_is_one_line(tmp_path, capsys, no_worker, command):
    a_file = tmp_path / "a-file"
    a_file.write_text("not a folder")
    argv = _commands_writing_to(a_file / "out", tmp_path)[command]
    capsys.readouterr()
    assert main(argv) == EXIT_USER_ERROR
    line = _one_error_line(capsys, argv[0])
    assert f"{a_file} is a file, not a folder" in line
    assert not (tmp_path / "m.png").exists()  # refused before the map was drawn


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux's /proc")
@pytest.mark.parametrize("command", COMMANDS)
def test_an_output_under_proc_is_one_line(tmp_path, capsys, no_worker, command):
    # As root os.access says yes here; only the trial write finds out.
    argv = _commands_writing_to(Path("/proc/rcr-sumo-test/out"), tmp_path)[command]
    capsys.readouterr()
    assert main(argv) == EXIT_USER_ERROR
    assert "cannot write into /proc" in _one_error_line(capsys, argv[0])


def test_an_unwritable_scenario_output_is_named_by_its_key(tmp_path, capsys, no_worker):
    (tmp_path / "a-file").write_text("")
    scenario = _scenario(tmp_path, 'output = "../out/grid-cross"', 'output = "a-file/out"')
    text = scenario.read_text().replace('output = "out"', 'output = "a-file/out"')
    scenario.write_text(text)
    assert main(["eval", str(scenario), "--methods", "zero", "--episodes", "1"]) == 2
    line = _one_error_line(capsys, "eval")
    assert "scenario.output" in line and "is a file, not a folder" in line


def test_a_map_picture_named_like_a_folder_is_one_line(tmp_path, capsys):
    assert main(["map", str(NETS_DIR / "grid"), "-o", str(tmp_path)]) == EXIT_USER_ERROR
    assert "is a folder, not a file name" in _one_error_line(capsys, "map")


# --- scenario errors that depend on the map -------------------------------------------------
MAP_MISTAKES = [
    ("start_xy_m = [150.0, 50.0]", r"agent\.start_xy_m = \[150\.0, 50\.0\] is inside a building"),
    ("start_xy_m = [5000.0, 95.8]", r"agent\.start_xy_m = \[5000\.0, 95\.8\] is off the map"),
    ("start_xy_m = [-10.25, 150.25]", r"is on no mapped ground \(no lane or polygon\)"),
    ("start_xy_m = [nan, 95.8]", r"agent\.start_xy_m = \[nan, 95\.8\]: must be \[x, y\], two fin"),
    ("start_xy_m = [40.0, 100.0]", r"\[40\.0, 100\.0\] is on road, which task\.formula forbids"),
    ("start_xy_m = [20.0, 20.0]", r"is on grass, which task\.formula forbids from the first"),
    ("start_xy_m = [99.75, 96.75]", r"is on crosswalk, which task\.formula forbids"),
]


@pytest.mark.parametrize("command", ["run", "eval"])
@pytest.mark.parametrize(("start", "message"), MAP_MISTAKES)
def test_map_dependent_mistakes_are_one_line_before_any_worker(
    tmp_path, capsys, no_worker, command, start, message
):
    scenario = _scenario(tmp_path, START, start)
    out = tmp_path / "logs"
    assert main([command, str(scenario), "--output", str(out)]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, command)
    assert re.search(message, line), line
    assert not out.exists()


def test_a_corrupt_net_is_one_line_before_any_worker(tmp_path, capsys, no_worker):
    net = tmp_path / "broken"
    net.mkdir()
    with gzip.open(net / "broken.net.xml.gz", "wt") as file:
        file.write("<net><edge id='a'")  # cut short
    scenario = _scenario(tmp_path, net=net)
    assert main(["run", str(scenario), "--output", str(tmp_path / "logs")]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, "run")
    assert "scenario.net: cannot read SUMO net" in line and "broken.net.xml.gz" in line


def test_a_start_on_ground_the_task_allows_passes_the_checks(tmp_path):
    # The same road start under a task that does not forbid the road: not refused.
    path = _scenario(tmp_path, START, "start_xy_m = [40.0, 100.0]")
    path.write_text(path.read_text().replace("G(!road & !crosswalk & !grass)", "G !grass"))
    semantic = load_scenario(path).check_on_map()
    assert semantic.shape[0] > 0


@pytest.mark.sumo
def test_a_users_error_in_a_worker_is_raised_once_not_retried(tmp_path, monkeypatch):
    # Past the parent's checks (called here without them), the worker finds the start on
    # the road: that comes back as the ScenarioError it is, from one worker, not two.
    scenario = load_scenario(_scenario(tmp_path, START, "start_xy_m = [40.0, 100.0]"))
    started = []
    real = episode_module.run_in_worker

    def counting(*args, **kwargs):
        started.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(episode_module, "run_in_worker", counting)
    jobs = batch_jobs(scenario, ("zero",), 1, tmp_path / "logs")
    with pytest.raises(ScenarioError, match=r"is on road, which task\.formula forbids"):
        run_local(jobs, 1, timeout_s=120)
    assert len(started) == 1


# --- analyze --reference --------------------------------------------------------------------
def test_analyze_reference_not_in_the_logs_names_the_methods_there(tmp_path, capsys):
    logs = _logs(tmp_path / "logs")
    capsys.readouterr()
    assert main(["analyze", str(logs), "--reference", "reactive"]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, "analyze")
    assert "--reference reactive: no log of that method; the logs' methods are full, zero" in line
    # without --reference, logs lacking reactive are analysed as before
    assert main(["analyze", str(logs)]) == 0
    assert main(["analyze", str(logs), "--reference", "full"]) == 0
    assert "full against each method" in capsys.readouterr().out


# --- a relaxation policy of the user's own (relaxation.method = "module:Class") -------------
EXAMPLES = REPO_ROOT / "docs" / "examples"
POLICY_MODULES = {  # module name -> its text, written into a folder put on sys.path
    "mypolicy_no_choose": "class Policy:\n    def __init__(self, config):\n        pass\n",
    "mypolicy_no_config": "class Policy:\n    def choose(self, context, options):\n        pass\n",
    "mypolicy_broken": "class Policy(:\n",
    "mypolicy_not_a_class": "def Policy(config):\n    return None\n",
}
POLICY_MISTAKES = [
    ("mypolicy_absent:Policy", r"module 'mypolicy_absent' does not import \(ModuleNotFoundError"),
    ("nearest_crosswalk_policy:Nope", r"module 'nearest_crosswalk_policy' has no 'Nope'"),
    ("mypolicy_no_choose:Policy", r"'Policy' has no choose\(context, candidates\) method"),
    ("mypolicy_no_config:Policy", r"'Policy' must be built as Policy\(config\)"),
    ("mypolicy_broken:Policy", r"module 'mypolicy_broken' does not import \(SyntaxError: "),
    ("mypolicy_not_a_class:Policy", r"'Policy' is a function, not a class"),
    ("mypolicy_no_choose", r"must be one of reactive, .*'package\.module:Class'"),
    (":Policy", r"'package\.module:Class' of a policy class: one module, one colon, one class"),
]


@pytest.fixture
def policy_modules(tmp_path, monkeypatch):
    folder = tmp_path / "policies"
    folder.mkdir()
    for name, text in POLICY_MODULES.items():
        (folder / f"{name}.py").write_text(text)
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.syspath_prepend(str(EXAMPLES))
    yield
    for name in POLICY_MODULES:
        sys.modules.pop(name, None)


@pytest.mark.parametrize("how", ["file", "--method", "eval"])
@pytest.mark.parametrize(("method", "message"), POLICY_MISTAKES)
def test_a_policy_class_that_fails_to_load_is_one_line_before_any_worker(
    tmp_path, capsys, no_worker, policy_modules, how, method, message
):
    if how == "file":
        scenario = _scenario(tmp_path, 'method = "reactive"', f'method = "{method}"')
        argv = ["run", str(scenario)]
    elif how == "--method":
        argv = ["run", str(_scenario(tmp_path)), "--method", method]
    else:
        argv = ["eval", str(_scenario(tmp_path)), "--methods", f"zero,{method}", "--episodes", "1"]
    out = tmp_path / "logs"
    assert main([*argv, "--output", str(out)]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, argv[0])
    if how == "eval" and ":" not in method:  # eval names an unknown method its own way
        message = r"unknown method 'mypolicy_no_choose'; choose from: .* or a policy class"
    assert re.search(message, line), line
    assert not out.exists()
