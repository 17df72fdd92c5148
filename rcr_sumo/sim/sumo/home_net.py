"""The net SUMO runs on: the town's net with a lone pedestrian "home" edge added far away.

The agent's person lives on the home edge while it is on no road or crossing (see
:mod:`rcr_sumo.sim.sumo.person`): there no vehicle sees it. The edge is written into the
net's XML text, so nothing else of the net changes. No libsumo here.
"""

from __future__ import annotations

import gzip
import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import InputError
from rcr_sumo.files import atomic_write

HOME_EDGE_ID = "rcr_home"
HOME_EDGE_LENGTH_M = 100.0
HOME_DISTANCE_M = 1000.0  # from the town's bounding box: far beyond any sensing range


@dataclass(frozen=True)
class HomeNet:
    """The derived net SUMO runs on: the source net plus the lone home edge."""

    path: Path
    source_path: Path
    edge_id: str
    start_xy_m: tuple[float, float]


def home_net(source_net: str | Path, cache_dir: str | Path) -> HomeNet:
    """The source net with the home edge added, built once into ``cache_dir``.

    The edge is written into the net's XML text (not rebuilt with netconvert, which moved
    lane shapes by up to 7.6 m on the OSM-derived ``downtown`` net): everything else stays
    byte for byte what the semantic map was rasterised from. The file is keyed by a digest
    of the source net and written atomically, so parallel workers may share the cache.
    """
    source_net = Path(source_net)
    if not source_net.is_file():
        raise InputError(f"net file {source_net} does not exist")
    raw = source_net.read_bytes()
    digest = hashlib.sha256(raw).hexdigest()[:16]
    name = source_net.name.removesuffix(".gz").removesuffix(".xml").removesuffix(".net")
    cache_dir = Path(cache_dir)
    target = cache_dir / f"{name}.home-{digest}.net.xml.gz"
    text = _net_text(raw, source_net)
    x0, y0 = _home_start(text, source_net)
    if not target.is_file():
        cache_dir.mkdir(parents=True, exist_ok=True)
        _write_atomically(target, _with_home_edge(text, x0, y0, source_net).encode())
    return HomeNet(target, source_net, HOME_EDGE_ID, (x0, y0))


def _net_text(raw: bytes, path: Path) -> str:
    try:
        data = gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw
        return data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read net {path}: {error}") from error


def _home_start(text: str, path: Path) -> tuple[float, float]:
    match = re.search(r'<location[^>]*convBoundary="([^"]+)"', text)
    if not match:
        raise InputError(f"{path} is not a SUMO net (no <location convBoundary=...>)")
    xmin, ymin, _xmax, _ymax = (float(v) for v in match.group(1).split(","))
    return xmin - HOME_DISTANCE_M, ymin - HOME_DISTANCE_M


def _with_home_edge(text: str, x0: float, y0: float, path: Path) -> str:
    if f'id="{HOME_EDGE_ID}"' in text:
        raise InputError(f"{path} already has an element with id {HOME_EDGE_ID!r}")
    x1 = x0 + HOME_EDGE_LENGTH_M
    edge = (
        f'    <edge id="{HOME_EDGE_ID}" from="{HOME_EDGE_ID}_a" to="{HOME_EDGE_ID}_b" '
        f'priority="-1">\n'
        f'        <lane id="{HOME_EDGE_ID}_0" index="0" allow="pedestrian" speed="1.50" '
        f'length="{HOME_EDGE_LENGTH_M:.2f}" width="3.00" '
        f'shape="{x0:.2f},{y0:.2f} {x1:.2f},{y0:.2f}"/>\n'
        f"    </edge>\n\n"
    )
    junctions = "".join(
        f'    <junction id="{HOME_EDGE_ID}_{end}" type="dead_end" x="{x:.2f}" y="{y0:.2f}" '
        f'incLanes="{inc}" intLanes="" shape="{x:.2f},{y0 + 1.5:.2f} {x:.2f},{y0 - 1.5:.2f}"/>\n'
        for end, x, inc in (("a", x0, ""), ("b", x1, f"{HOME_EDGE_ID}_0"))
    )
    # edges come before traffic lights and junctions; junctions before connections. A tag
    # name must end in white space: netconvert's header comment lists its options, and
    # "<connection-files value=...>" there once took the junctions into the comment.
    first_after_edges = re.search(r"^\s*<(tlLogic|junction)\s", text, re.M)
    if first_after_edges is None:
        raise InputError(f"{path} has no junctions: not a SUMO net")
    text = text[: first_after_edges.start()] + "\n" + edge + text[first_after_edges.start() + 1 :]
    after_junctions = re.search(r"^\s*<(connection|prohibition|roundabout)\s|^</net>", text, re.M)
    if after_junctions is None:
        raise InputError(f"{path} is truncated (no </net>)")
    cut = after_junctions.start()
    return text[:cut] + junctions + text[cut:]


def _write_atomically(target: Path, data: bytes) -> None:
    with atomic_write(target) as stream:
        stream.write(gzip.compress(data, compresslevel=5, mtime=0))
