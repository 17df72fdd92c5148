"""sumo-gui as the simulation: started with the episode's command line, driven through traci.

The eclipse-sumo wheel ships ``sumo-gui`` beside ``sumo``; it gets the same options (so the
same net, traffic, seed and step length: the same episode), plus ``--start`` (run without
waiting for the play button) and ``--quit-on-end`` (the window closes with the episode).
It starts in its own process, so whatever stops it (no display, a missing system library)
shows as its exit and the last lines it wrote; those become one :class:`GuiError` line.
"""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import traci

from rcr_sumo.errors import RcrError, SimulationError
from rcr_sumo.sumo_tools import binary, last_error_lines, sumo_env

GUI_PROGRAM = "sumo-gui"
CLOSE_TIMEOUT_S = 10.0  # for sumo-gui to exit after the connection is closed


class GuiError(SimulationError):
    """sumo-gui cannot start or stopped (no display, a library missing, window closed)."""


@dataclass(frozen=True)
class GuiSettings:
    """How an episode is shown in sumo-gui (options of ``rcr-sumo run``, not of a scenario)."""

    # the view around the agent is saved here (sumo-gui's own screenshot; .png) ...
    screenshot_path: Path | None = None
    # ... this many seconds into the episode (None, or an episode that ends sooner: its end)
    screenshot_at_s: float | None = None
    # sumo-gui must accept traci's connection within this long (a big net loads slowly)
    start_timeout_s: float = 60.0
    # the window's size in pixels (a screenshot is its view's: the window less its menus)
    window_size_px: tuple[int, int] = (1000, 750)

    def __post_init__(self) -> None:
        shot = self.screenshot_path
        if shot is not None and Path(shot).suffix.lower() != ".png":
            raise GuiError(f"the screenshot must be a .png file, got {str(shot)!r}")
        at_s = self.screenshot_at_s
        if at_s is not None and not (at_s >= 0 and shot is not None):
            raise GuiError(f"a screenshot's time must be zero or more, with a screenshot path; "
                           f"got {at_s}")
        if not self.start_timeout_s > 0:
            raise GuiError(f"start_timeout_s must be positive, got {self.start_timeout_s}")
        if len(self.window_size_px) != 2 or min(self.window_size_px) < 100:
            raise GuiError(f"window_size_px must be two sizes of 100 px or more, got "
                           f"{self.window_size_px}")


def gui_program() -> Path:
    """The wheel's sumo-gui; a :class:`GuiError` saying why it cannot open a window here."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        raise GuiError(
            "--gui needs a display and DISPLAY is not set (on a machine without a screen, "
            "run under Xvfb: xvfb-run -a rcr-sumo run ... --gui)"
        )
    try:
        return binary(GUI_PROGRAM)
    except RcrError as error:  # the wheel lacks it
        raise GuiError(str(error)) from error


class SumoGui:
    """The sumo-gui process of one simulation and traci's connection to it."""

    def __init__(self, settings: GuiSettings):
        self.settings = settings
        self._process: subprocess.Popen | None = None
        self._stderr: tempfile._TemporaryFileWrapper | None = None

    def start(self, command: list[str]) -> None:
        """Start sumo-gui with ``command``'s options (``command[0]``, the ``sumo`` binary, is
        replaced) and connect traci to it."""
        port = traci.getFreeSocketPort()
        width, height = self.settings.window_size_px
        args = [
            str(gui_program()), *command[1:],
            "--start", "true", "--quit-on-end", "true",
            "--window-size", f"{width},{height}",
            "--remote-port", str(port),
        ]
        self._stderr = tempfile.TemporaryFile(mode="w+")
        self._process = subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=self._stderr, env=sumo_env()
        )
        retries = int(self.settings.start_timeout_s)  # traci waits 1 s between tries
        try:
            # traci prints each failed try on stdout, which holds the run's result table
            with contextlib.redirect_stdout(io.StringIO()):
                traci.init(port, numRetries=retries, proc=self._process)
        except (traci.TraCIException, traci.FatalTraCIError) as error:
            reason = self._why_it_stopped() or str(error)
            self._stop_process()
            raise GuiError(f"sumo-gui could not start: {reason}") from error

    def close(self) -> None:
        """Close the connection; sumo-gui quits on its end (killed if it does not)."""
        try:
            traci.close()
        except (traci.TraCIException, traci.FatalTraCIError):
            pass  # the window was closed already
        self._stop_process()

    def _why_it_stopped(self) -> str:
        """The last lines sumo-gui wrote on stderr, if it has exited."""
        if self._process is None or self._process.poll() is None or self._stderr is None:
            return ""
        self._stderr.seek(0)
        tail = last_error_lines(self._stderr.read())
        return f"{tail} (exit {self._process.returncode})"

    def _stop_process(self) -> None:
        process, self._process = self._process, None
        if process is not None:
            try:
                process.wait(timeout=CLOSE_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None
