"""Where a town's files live: one folder per net.

A net folder ``nets/NAME/`` holds

- ``NAME.net.xml.gz``: the SUMO net (with sidewalks, crossings and walking areas);
- ``NAME.poly.xml.gz``: polygons whose ``type`` is a semantic label key (``grass``,
  ``building``); optional, a net without green areas or buildings has none;
- ``source/``: the file it was built from, with its attribution (see nets/README.md).

Plain ``.xml`` names are accepted as well as ``.xml.gz``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import InputError


@dataclass(frozen=True)
class NetFiles:
    name: str
    folder: Path
    net_path: Path
    poly_path: Path | None

    @staticmethod
    def in_folder(folder: str | Path, name: str | None = None) -> NetFiles:
        """The (expected) files of net folder ``folder``; nothing needs to exist yet."""
        folder = Path(folder)
        name = name or folder.name
        return NetFiles(name, folder, folder / f"{name}.net.xml.gz", folder / f"{name}.poly.xml.gz")


def _first_existing(folder: Path, names: list[str]) -> Path | None:
    for candidate in names:
        path = folder / candidate
        if path.is_file():
            return path
    return None


def resolve_net(spec: str | Path, nets_dir: str | Path = "nets") -> NetFiles:
    """Find a net from a folder path, a ``.net.xml[.gz]`` path, or a bare name in ``nets_dir``."""
    spec_path = Path(spec)
    if spec_path.is_file() and spec_path.name.endswith((".net.xml", ".net.xml.gz")):
        name = spec_path.name.removesuffix(".gz").removesuffix(".net.xml")
        poly = _first_existing(spec_path.parent, [f"{name}.poly.xml.gz", f"{name}.poly.xml"])
        return NetFiles(name, spec_path.parent, spec_path, poly)
    if spec_path.is_dir():
        folder = spec_path
    elif not spec_path.parent.parts and (Path(nets_dir) / spec_path).is_dir():
        folder = Path(nets_dir) / spec_path
    else:
        raise InputError(f"no net {str(spec)!r}: {_known_nets_hint(nets_dir)}")
    name = folder.name
    net = _first_existing(folder, [f"{name}.net.xml.gz", f"{name}.net.xml"])
    if net is None:
        raise InputError(
            f"{folder} holds no {name}.net.xml.gz; build it with 'rcr-sumo convert' "
            "(see nets/README.md)"
        )
    poly = _first_existing(folder, [f"{name}.poly.xml.gz", f"{name}.poly.xml"])
    return NetFiles(name, folder, net, poly)


def _known_nets_hint(nets_dir: str | Path) -> str:
    folder = Path(nets_dir)
    known = sorted(p.name for p in folder.iterdir() if p.is_dir()) if folder.is_dir() else []
    if known:
        return f"give a net folder, a .net.xml file, or one of: {', '.join(known)}"
    return "give a net folder or a .net.xml file"


def read_credit(folder: Path) -> str | None:
    """The data credit of a net folder, from source/ATTRIBUTION (its ``Credit:`` line, else
    its first line that is not the ``Source:`` line)."""
    attribution = folder / "source" / "ATTRIBUTION"
    if not attribution.is_file():
        return None
    lines = [line.strip() for line in attribution.read_text().splitlines() if line.strip()]
    for line in lines:
        if line.startswith("Credit:"):
            return line.removeprefix("Credit:").strip()
    others = [line for line in lines if not line.startswith("Source:")]
    return others[0] if others else None
