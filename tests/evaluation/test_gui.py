"""``rcr-sumo run --gui``: the same episode in sumo-gui, drawn; and why it cannot start.

The window runs on a virtual display (Xvfb). Without Xvfb, or with a sumo-gui that cannot
run here (a system library missing), the tests that need a window are skipped and say why;
with ``RCR_SUMO_REQUIRE_GUI=1`` (``.ci/run`` sets it, and installs Xvfb and the libraries)
they fail instead, so CI never silently loses them.
"""

from __future__ import annotations

import os
import select
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.evaluation.episode import EpisodeRequest, run_episode
from rcr_sumo.sim.sumo.gui_overlay import AGENT_COLOR
from rcr_sumo.sumo_tools import binary, sumo_env
from tests.conftest import REPO_ROOT

GRID_CROSS = REPO_ROOT / "scenarios" / "grid-cross.toml"
REQUIRE_GUI_VARIABLE = "RCR_SUMO_REQUIRE_GUI"
SCREEN = "1280x1024x24"


def gui_is_required() -> bool:
    """``1``: the GUI tests must run; ``0`` or unset: they may skip; anything else a typo."""
    value = os.environ.get(REQUIRE_GUI_VARIABLE, "")
    if value not in ("", "0", "1"):
        pytest.fail(f"{REQUIRE_GUI_VARIABLE} must be 1 or 0, not {value!r}", pytrace=False)
    return value == "1"


def _cannot_run_gui(reason: str) -> None:
    if gui_is_required():
        pytest.fail(f"{reason}, and {REQUIRE_GUI_VARIABLE}=1 requires it", pytrace=False)
    pytest.skip(f"{reason}; set {REQUIRE_GUI_VARIABLE}=1 to make this a failure")


def _need_sumo_gui() -> None:
    """Skip (or fail) unless the wheel's sumo-gui runs here: its libraries load."""
    done = subprocess.run(
        [str(binary("sumo-gui")), "--version"], env=sumo_env(), capture_output=True,
        text=True, timeout=60, check=False,
    )
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:]
        _cannot_run_gui(f"sumo-gui does not run here ({' '.join(tail)})")


@pytest.fixture
def virtual_display() -> Iterator[str]:
    """A fresh Xvfb display (":N"), closed after the test."""
    required = gui_is_required()  # read even when Xvfb is present: a typo shows in CI too
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        _cannot_run_gui("Xvfb is not on PATH (Debian: apt-get install xvfb)")
    _need_sumo_gui()
    read_end, write_end = os.pipe()
    server = subprocess.Popen(
        [xvfb, "-displayfd", str(write_end), "-screen", "0", SCREEN, "-nolisten", "tcp"],
        pass_fds=(write_end,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    os.close(write_end)
    try:
        ready, _, _ = select.select([read_end], [], [], 30.0)
        number = os.read(read_end, 64).decode().strip() if ready else ""
        if not number:
            _cannot_run_gui("Xvfb did not start" + (" (required)" if required else ""))
        yield f":{number}"
    finally:
        os.close(read_end)
        server.terminate()
        server.wait(timeout=30)


def _one_error_line(capsys, command: str) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"rcr-sumo {command}: error: "), lines
    return lines[0]


def _agent_pixels_near_the_centre(picture: Path) -> int:
    """How many pixels of the agent's colour lie within 10% of the picture's centre."""
    pixels = image.imread(picture)[..., :3]
    if pixels.dtype != np.uint8:
        pixels = np.round(pixels * 255).astype(int)
    height, width = pixels.shape[:2]
    box = pixels[int(height * 0.4) : int(height * 0.6), int(width * 0.4) : int(width * 0.6)]
    close = np.abs(box.astype(int) - np.array(AGENT_COLOR[:3])).max(axis=-1) <= 30
    return int(close.sum())


@pytest.mark.sumo
@pytest.mark.slow
def test_the_gui_runs_the_same_episode_and_shows_the_agent(tmp_path, virtual_display):
    # The README's command for docs/sumo-gui.png, on a virtual display.
    shot, gui_out = tmp_path / "sumo-gui.png", tmp_path / "gui"
    env = {**os.environ, "DISPLAY": virtual_display}
    argv = [
        sys.executable, "-m", "rcr_sumo", "run", str(GRID_CROSS), "--gui",
        "--gui-screenshot", str(shot), "--gui-screenshot-at", "96", "--output", str(gui_out),
    ]
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "goal reached" in done.stdout
    plain = run_episode(EpisodeRequest(str(GRID_CROSS), output_dir=str(tmp_path / "plain")))
    with_gui = load_logs(sorted(gui_out.glob("*.mcap")), steps=True)
    without = load_logs([plain.log_path], steps=True)
    assert len(without.steps) == plain.steps > 1000
    assert with_gui.steps.equals(without.steps)  # step for step
    assert with_gui.episodes.iloc[0]["outcome"] == without.episodes.iloc[0]["outcome"]
    # sumo-gui's own screenshot, centred on the agent as it crosses: its marker is there
    assert _agent_pixels_near_the_centre(shot) >= 20
    pixels = image.imread(shot)[..., :3]
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 10  # a town, not a blank view
    assert not list(tmp_path.glob(".*partial*"))


def test_without_a_display_the_gui_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["run", str(GRID_CROSS), "--gui", "--output", str(tmp_path)]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, "run")
    assert "--gui needs a display and DISPLAY is not set" in line and "xvfb-run" in line


@pytest.mark.sumo
def test_a_gui_that_cannot_open_its_display_is_one_line(tmp_path, capsys, monkeypatch):
    _need_sumo_gui()
    monkeypatch.setenv("DISPLAY", ":97531")  # no X server there
    argv = ["run", str(GRID_CROSS), "--gui", "--output", str(tmp_path), "--in-process"]
    assert main(argv) == EXIT_USER_ERROR
    line = _one_error_line(capsys, "run")
    assert "sumo-gui could not start" in line and "unable to open display" in line


@pytest.mark.parametrize(
    ("argv_tail", "expected"),
    [
        (["--gui-screenshot", "x.png"], "--gui-screenshot needs --gui"),
        (["--gui", "--gui-screenshot-at", "5"], "--gui-screenshot-at needs --gui-screenshot"),
        (["--gui", "--gui-screenshot", "x.png", "--gui-screenshot-at", "-1"],
         "--gui-screenshot-at must be zero or more"),
        (["--gui", "--gui-screenshot", "x.jpg"], "the screenshot must be a .png file"),
        (["--gui", "--gui-screenshot", "/proc/rcr-sumo-test/x.png"], "cannot write into /proc"),
    ],
)
def test_gui_options_that_cannot_work_are_one_line(tmp_path, capsys, monkeypatch, argv_tail,
                                                   expected):
    monkeypatch.setenv("DISPLAY", ":97531")  # the options are checked before the display
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(GRID_CROSS), *argv_tail]) == EXIT_USER_ERROR
    assert expected in _one_error_line(capsys, "run")


def test_eval_says_gui_is_for_run(capsys):
    assert main(["eval", str(GRID_CROSS), "--gui"]) == EXIT_USER_ERROR
    line = _one_error_line(capsys, "eval")
    assert "--gui is for `rcr-sumo run` (one episode)" in line


def test_ci_installs_xvfb_and_requires_the_gui_tests():
    """CI must run the GUI tests, not skip them (as for spin: tests/test_project.py)."""
    ci_lines = [line.strip() for line in (REPO_ROOT / ".ci" / "run").read_text().splitlines()]
    assert f"export {REQUIRE_GUI_VARIABLE}=1" in ci_lines
    installs = " ".join(line for line in ci_lines if "apt-get install" in line or "lib" in line)
    assert "xvfb" in installs.split() and "libgl1" in installs.split()
    readme = (REPO_ROOT / "README.md").read_text()
    assert f"{REQUIRE_GUI_VARIABLE}=1" in readme
