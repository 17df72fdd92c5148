"""SUMO's own outputs of an episode ([sumo] outputs) and ``rcr-sumo run --save-sumocfg``."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.errors import ConfigError
from rcr_sumo.evaluation.episode import EpisodeRequest, run_episode
from rcr_sumo.sim.sumo.config import SUMO_OUTPUTS, SumoConfig, sumo_command
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sumo_tools import binary, sumo_env
from tests.conftest import NETS_DIR, REPO_ROOT

GRID_CROSS = REPO_ROOT / "scenarios" / "grid-cross.toml"


def _scenario(tmp_path: Path, limit_s: float | None = None, extra: str = "") -> Path:
    """grid-cross with its net made absolute, output into tmp, optionally shorter."""
    text = GRID_CROSS.read_text().replace('net = "../nets/grid"', f'net = "{NETS_DIR / "grid"}"')
    text = text.replace('output = "../out/grid-cross"', f'output = "{tmp_path / "out"}"')
    if limit_s is not None:
        text = text.replace("time_limit_s = 300", f"time_limit_s = {limit_s:g}")
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "s.toml"
    path.write_text(text + extra)
    return path


def _one_error_line(capsys, command: str) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"rcr-sumo {command}: error: "), lines
    return lines[0]


def test_only_sumos_standard_outputs_each_once():
    with pytest.raises(ConfigError, match=r"out of fcd, tripinfo.*\('fcdx' is not one\)"):
        SumoConfig(outputs=("fcdx",))
    with pytest.raises(ConfigError, match="names each output once"):
        SumoConfig(outputs=("fcd", "fcd"))
    assert SumoConfig(outputs=tuple(SUMO_OUTPUTS)).outputs == tuple(SUMO_OUTPUTS)


@pytest.mark.sumo
def test_outputs_go_to_the_prefix_before_the_extra_arguments():
    config = SumoConfig(outputs=("tripinfo", "fcd"), extra_args=("--begin", "5"))
    command = sumo_command(Path("n.net.xml"), TrafficFiles(), config, Path("out/ep"))
    assert command[-6:] == [
        "--tripinfo-output", "out/ep.tripinfo.xml", "--fcd-output", "out/ep.fcd.xml",
        "--begin", "5",
    ]
    assert "--fcd-output" not in sumo_command(Path("n.net.xml"), TrafficFiles(), config)


@pytest.mark.sumo
@pytest.mark.slow
def test_sumos_outputs_are_written_and_change_no_step(tmp_path):
    plain = _scenario(tmp_path / "plain", limit_s=30)
    outputs = '\n[sumo]\noutputs = ["fcd", "tripinfo", "emissions", "summary"]\n'
    asked = _scenario(tmp_path / "asked", limit_s=30, extra=outputs)
    runs = [run_episode(EpisodeRequest(str(path), picture=False)) for path in (plain, asked)]
    steps = [load_logs([run.log_path], steps=True).steps for run in runs]
    assert len(steps[0]) == 300
    assert steps[0].equals(steps[1])
    folder = Path(runs[1].log_path).parent
    for ending in ("fcd", "tripinfo", "emissions", "summary"):
        written = folder / f"{runs[1].episode_id}.{ending}.xml"
        text = written.read_text()
        assert text.rstrip().endswith(">") and "</" in text[-200:], ending  # closed by SUMO
    fcd = (folder / f"{runs[1].episode_id}.fcd.xml").read_text()
    assert '<person id="rcr_agent"' in fcd  # the agent as SUMO had it
    assert not list(Path(runs[0].log_path).parent.glob("*.xml"))


@pytest.mark.sumo
def test_the_saved_sumocfg_runs_in_plain_sumo(tmp_path, capsys):
    scenario = _scenario(tmp_path, extra='\n[sumo]\noutputs = ["summary"]\n')
    target = tmp_path / "saved" / "grid.sumocfg"
    assert main(["run", str(scenario), "--save-sumocfg", str(target)]) == 0
    assert "wrote" in capsys.readouterr().out
    names = sorted(p.name for p in target.parent.iterdir())
    assert "grid.net.xml.gz" in names and "grid.poly.xml.gz" in names
    assert any(name.endswith(".rou.xml") for name in names)
    assert not [name for name in names if name.startswith(".")]  # no partial file left
    text = target.read_text()
    assert '<net-file value="grid.net.xml.gz"/>' in text  # relative: the folder can move
    assert '<seed value="1"/>' in text and '<step-length value="0.1"/>' in text
    moved = tmp_path / "moved"
    target.parent.rename(moved)
    done = subprocess.run(
        [str(binary("sumo")), "-c", "grid.sumocfg", "--end", "5"],
        cwd=moved, env=sumo_env(), capture_output=True, text=True, timeout=60, check=False,
    )
    assert done.returncode == 0, done.stderr
    summary = (moved / "grid.summary.xml").read_text()
    assert 'time="4.90"' in summary  # it ran the steps, with the scenario's step length


@pytest.mark.parametrize(
    ("argv_tail", "expected"),
    [
        (["--save-sumocfg", "/proc/rcr-sumo-test/a.sumocfg"], "cannot write into /proc"),
        (["--save-sumocfg", "{tmp}/a-file/a.sumocfg"], "a-file is a file, not a folder"),
        (["--save-sumocfg", "{tmp}/a.cfg"], "the file name must end in .sumocfg"),
        (["--save-sumocfg", "{tmp}"], "is a folder, not a file name"),
    ],
)
def test_a_sumocfg_that_cannot_be_written_is_one_line(tmp_path, capsys, argv_tail, expected):
    (tmp_path / "a-file").write_text("not a folder")
    argv = ["run", str(_scenario(tmp_path)), *(a.format(tmp=tmp_path) for a in argv_tail)]
    assert main(argv) == EXIT_USER_ERROR
    assert expected in _one_error_line(capsys, "run")
    assert not list(tmp_path.glob("*.sumocfg"))


def test_an_unknown_output_in_a_scenario_is_one_line(tmp_path, capsys):
    scenario = _scenario(tmp_path, extra='\n[sumo]\noutputs = ["fcd", "trips"]\n')
    assert main(["run", str(scenario)]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, "run")
    assert 'sumo.outputs = ["fcd", "trips"]' in line and "'trips' is not one" in line


def test_eval_says_save_sumocfg_is_for_run(tmp_path, capsys):
    argv = ["eval", str(_scenario(tmp_path)), "--save-sumocfg", str(tmp_path / "a.sumocfg")]
    assert main(argv) == EXIT_USER_ERROR
    assert "--save-sumocfg is for `rcr-sumo run`" in _one_error_line(capsys, "eval")
