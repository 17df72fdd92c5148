"""Where rcr-sumo keeps what it can rebuild: one cache folder, never a net's own folder.

The semantic map of a net and its instance map, the net with the home edge, its street
geometry and the random traffic on it take seconds to minutes to build, so they are kept.
A net's folder may be read-only (an installed package, a shared checkout), so all of them
live under one root, the first of:

1. the ``--cache-dir`` option of the command (``run``, ``eval``, ``map``, ``analyze``);
2. the environment variable ``RCR_SUMO_CACHE_DIR``;
3. ``$XDG_CACHE_HOME/rcr-sumo``, else ``~/.cache/rcr-sumo``.

Each file's name holds a digest of the content it was built from, so nets of one name in
different folders never share a file, and an edited net gets a new one. Removing the folder
is always safe: everything in it is built again when needed.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Mapping
from pathlib import Path

from rcr_sumo.errors import InputError

CACHE_DIR_ENV = "RCR_SUMO_CACHE_DIR"
_FOLDER_NAME = "rcr-sumo"
_REMEDY = f"give --cache-dir DIR or set {CACHE_DIR_ENV} to a folder you can write"


def _chosen_root(explicit: str | Path | None, environ: Mapping[str, str]) -> tuple[Path, str]:
    """The cache root and what chose it (for the error message)."""
    if explicit is not None and str(explicit) != "":
        return Path(explicit).expanduser(), "--cache-dir"
    if environ.get(CACHE_DIR_ENV):
        return Path(environ[CACHE_DIR_ENV]).expanduser(), CACHE_DIR_ENV
    xdg = environ.get("XDG_CACHE_HOME", "")
    if Path(xdg).is_absolute():  # the XDG spec: a relative (or empty) value is ignored
        return Path(xdg) / _FOLDER_NAME, "XDG_CACHE_HOME"
    try:
        return Path.home() / ".cache" / _FOLDER_NAME, "the default"
    except RuntimeError:  # no HOME and no password entry: nowhere to default to
        raise InputError(f"no home folder for the cache; {_REMEDY}") from None


def cache_root(
    explicit: str | Path | None = None, environ: Mapping[str, str] | None = None
) -> Path:
    """The absolute cache folder, created if needed; ``explicit`` (a ``--cache-dir``)
    first, then the environment (``os.environ`` unless given).

    Raises InputError (one line) if the folder cannot be created or written.
    """
    root, chosen_by = _chosen_root(explicit, os.environ if environ is None else environ)
    root = root.absolute()
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise InputError(
            f"cache folder {root} (from {chosen_by}) cannot be created: {reason}; {_REMEDY}"
        ) from None
    if not os.access(root, os.W_OK | os.X_OK):
        raise InputError(f"cache folder {root} (from {chosen_by}) is not writable; {_REMEDY}")
    return root


def add_cache_dir_option(parser: argparse.ArgumentParser) -> None:
    """The ``--cache-dir`` option of every command that builds or reads caches."""
    parser.add_argument(
        "--cache-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help=f"folder for rebuildable caches: semantic maps, derived nets, traffic (default: "
        f"${CACHE_DIR_ENV}, else $XDG_CACHE_HOME/rcr-sumo or ~/.cache/rcr-sumo)",
    )
