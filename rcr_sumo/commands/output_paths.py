"""Output paths the user gave, checked before any work starts.

A command that can only fail at its very end (a picture after a 15 s episode, CSVs after
reading a thousand logs, a batch of workers that all die on the same folder) should say so
at once, in one line. These checks create nothing: they find the nearest folder that
exists on the way to the output and prove it writable (``os.access`` and a trial file,
since root passes ``os.access`` on a read-only mount), so a refused command leaves no
empty output folder behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from rcr_sumo.errors import InputError


def check_output_folder(path: str | Path, option: str) -> Path:
    """``path`` is, or can be made, a folder this process can write files into."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{option} {path}: exists and is not a folder")
    _check_nearest_folder(path, option)
    return path


def check_output_file(path: str | Path, option: str) -> Path:
    """``path`` can be written as a file (its folder may not exist yet)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{option} {path}: is a folder, not a file name")
    _check_nearest_folder(path.parent, option, shown=path)
    return path


def _check_nearest_folder(folder: Path, option: str, shown: Path | None = None) -> None:
    shown = folder if shown is None else shown
    existing = Path(os.path.abspath(folder))
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"{option} {shown}: {existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{option} {shown}: cannot write into {existing} (permission denied)")
    try:
        with tempfile.TemporaryFile(dir=existing, prefix=".rcr-sumo-write-test-"):
            pass
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise InputError(f"{option} {shown}: cannot write into {existing} ({reason})") from None
