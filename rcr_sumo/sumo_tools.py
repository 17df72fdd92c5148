"""Finding and running SUMO's programs and tools from the ``eclipse-sumo`` package.

No system SUMO and no hand-set SUMO_HOME: the ``sumo`` package on PyPI knows where its
binaries are. Programs are always run with argument lists, never a shell string.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from rcr_sumo.errors import RcrError


def sumo_home() -> Path:
    """The SUMO_HOME of the installed ``eclipse-sumo`` package."""
    try:
        import sumo  # the eclipse-sumo package
    except ImportError as error:  # pragma: no cover - a broken install
        raise RcrError(
            "the eclipse-sumo package is not installed: pip install eclipse-sumo"
        ) from error
    return Path(sumo.SUMO_HOME)


def binary(name: str) -> Path:
    """Path of a SUMO program (``sumo``, ``netconvert``, ``polyconvert``, ``netgenerate``...)."""
    path = sumo_home() / "bin" / name
    if not path.exists():
        raise RcrError(f"SUMO program {name!r} not found in {path.parent}; reinstall eclipse-sumo")
    return path


def tool_script(relative: str) -> Path:
    """Path of a script in SUMO's tools folder, e.g. ``randomTrips.py``."""
    path = sumo_home() / "tools" / relative
    if not path.exists():
        raise RcrError(f"SUMO tool {relative!r} not found in {path.parent}; reinstall eclipse-sumo")
    return path


def sumo_env() -> dict[str, str]:
    """Environment for SUMO programs: SUMO_HOME set, PROJ's data found (no proj.db warning)."""
    env = dict(os.environ)
    home = sumo_home()
    env["SUMO_HOME"] = str(home)
    proj = home / "data" / "proj"
    if proj.is_dir():
        env.setdefault("PROJ_LIB", str(proj))
        env.setdefault("PROJ_DATA", str(proj))
    return env


def run_program(
    args: Sequence[str | os.PathLike],
    *,
    error_type: type[RcrError] = RcrError,
    what: str,
    timeout_s: float = 600.0,
    cwd: str | os.PathLike | None = None,
) -> subprocess.CompletedProcess:
    """Run a SUMO program or tool; on failure raise ``error_type`` with stderr's last lines.

    ``args[0]`` may be a program name (looked up with :func:`binary`) or a path; a ``.py``
    path runs with the current Python interpreter.
    """
    argv = [str(a) for a in args]
    if argv[0].endswith(".py"):
        argv = [sys.executable, *argv]
    elif os.sep not in argv[0]:
        argv[0] = str(binary(argv[0]))
    try:
        done = subprocess.run(
            argv,
            capture_output=True,
            text=True,
            env=sumo_env(),
            timeout=timeout_s,
            cwd=cwd,
            check=False,
        )
    except subprocess.TimeoutExpired as error:
        raise error_type(
            f"{what}: {Path(argv[0]).name} did not finish in {timeout_s:.0f} s"
        ) from error
    if done.returncode != 0:
        tail = last_error_lines(done.stderr or done.stdout)
        code = done.returncode
        reason = f"crashed (signal {-code})" if code < 0 else f"failed (exit {code})"
        raise error_type(f"{what}: {Path(argv[0]).name} {reason}: {tail}")
    return done


def last_error_lines(text: str, keep: int = 2) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    errors = [line for line in lines if line.lower().startswith(("error", "fatal"))]
    chosen = (errors or lines)[-keep:]
    return " / ".join(chosen) if chosen else "no message"
