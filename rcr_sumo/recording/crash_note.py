"""Why an episode's worker died, on disk next to the log it left: ``NAME.crash.json``.

A worker killed by a signal cannot write anything itself, and its log (``NAME.mcap.partial``,
cut off mid-write) cannot be appended to by anyone else. So the process that waited for the
worker writes this small JSON note beside the log, and the reader attaches it to the log, so
that ``rcr-sumo analyze`` says "incomplete log: crashed: killed by SIGKILL" instead of only
"file ends without footer".

The note is written atomically (a temporary name, then a rename). A new attempt of the same
episode removes it when its recorder starts (:func:`remove_crash_note`): the note describes
the log beside it, and that log is about to be replaced.
"""

from __future__ import annotations

import json
from pathlib import Path

from rcr_sumo.files import atomic_write
from rcr_sumo.recording.records import Outcome

CRASH_NOTE_SUFFIX = ".crash.json"
_LOG_SUFFIXES = (".mcap.partial", ".mcap")


def crash_note_path(log_path: str | Path) -> Path:
    """``out/X.mcap`` or ``out/X.mcap.partial`` -> ``out/X.crash.json``."""
    log_path = Path(log_path)
    name = log_path.name
    for suffix in _LOG_SUFFIXES:
        if name.endswith(suffix):
            name = name.removesuffix(suffix)
            break
    return log_path.with_name(name + CRASH_NOTE_SUFFIX)


def write_crash_note(log_path: str | Path, reason: str, **details) -> Path:
    """Write the note of the episode whose log is (or would have been) ``log_path``.

    ``reason`` is one line ("killed by SIGKILL"); ``details`` (exit code, the full failure
    text, wall seconds) must be JSON-serialisable. Raises OSError if it cannot be written.
    """
    path = crash_note_path(log_path)
    note = {"reason": " ".join(reason.split()), "log": Path(log_path).name, **details}
    with atomic_write(path, "w") as stream:  # never a half-written note under the final name
        stream.write(json.dumps(note, indent=1) + "\n")
    return path


def read_crash_note(log_path: str | Path) -> str | None:
    """The one-line reason of the note beside ``log_path``; None if there is no note.

    An unreadable note is itself a reason worth showing, so it is never an error.
    """
    path = crash_note_path(log_path)
    try:
        note = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as error:
        return f"unreadable crash note {path.name}: {error}"
    reason = note.get("reason") if isinstance(note, dict) else None
    return str(reason) if reason else f"crash note {path.name} gives no reason"


def crashed_because(reason: str) -> str:
    """How a log's problems say that its worker died: ``crashed: killed by SIGKILL``."""
    return f"{Outcome.CRASHED.value}: {reason}"


def remove_crash_note(log_path: str | Path) -> None:
    crash_note_path(log_path).unlink(missing_ok=True)
