"""Writing a file all at once: readers see the old file or the whole new one, never half.

Every file rcr-sumo writes in one go (a cached raster, a derived net, a picture, a crash
note) goes through :func:`atomic_write`. Parallel workers of a batch often write the same
cache file at the same moment, so each writer has a temporary file of its own beside the
target, and the last rename wins (the files are the same).
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

_NEW_FILE_MODE = 0o666  # what open() asks for; the process's umask takes its share
_NAME_ATTEMPTS = 100


def _create_temporary(target: Path) -> tuple[int, Path]:
    """A new, empty file in the target's folder, open for writing, under a unique name.

    Created with os.open and mode 0o666, so the umask gives it the permissions any new
    file gets (mkstemp's 0o600 hid shared caches from other users).
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(_NAME_ATTEMPTS):
        temporary = target.with_name(f".{target.name}.{secrets.token_hex(6)}.partial")
        try:
            return os.open(temporary, flags, _NEW_FILE_MODE), temporary
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name beside {target}")


@contextmanager
def atomic_write(target: str | Path, mode: str = "wb") -> Iterator[IO]:
    """Write ``target`` through the yielded stream; it appears under its name only whole.

    ``mode`` is ``"wb"`` (bytes) or ``"w"`` (UTF-8 text, newlines as written). The folder
    must exist. On leaving the block the data is flushed and fsynced (so a power cut after
    the rename cannot leave an empty file under the final name: a cache check would take
    it for a valid file), then renamed over ``target``. If anything fails, the exception
    included that ends the block, the temporary file is removed and an old ``target`` is
    left as it was.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write mode must be 'wb' or 'w', got {mode!r}")
    target = Path(target)
    handle, temporary = _create_temporary(target)
    try:
        text = {"encoding": "utf-8", "newline": ""} if mode == "w" else {}
        with os.fdopen(handle, mode, **text) as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
