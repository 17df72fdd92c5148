"""Town conversion: OpenStreetMap / OpenDRIVE file (or a synthetic grid) -> a net folder.

A net folder (see :mod:`rcr_sumo.maps.nets`) holds ``NAME.net.xml.gz`` with sidewalks,
crossings and walking areas, ``NAME.poly.xml.gz`` with ``grass``/``building`` polygons in the
net's x/y frame, and ``source/`` with the input file and its attribution.

Everything is built in a hidden temp folder next to the target and renamed into place only
when every step succeeded: a failed or interrupted conversion never leaves files that look
like a good net. Every failure a user can cause is an :class:`InputError` (bad input) or a
:class:`ConversionError` (the tools could not make a usable net), one line each.
"""

from __future__ import annotations

import gzip
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from xml.etree import ElementTree

from rcr_sumo.errors import ConversionError, InputError
from rcr_sumo.maps.convert_clip import LonLatBox
from rcr_sumo.maps.convert_grid import GridSpec, generate_grid_net, grid_polygons, netgenerate_args
from rcr_sumo.maps.convert_osm import header_box, write_osm_xml
from rcr_sumo.maps.convert_polygons import read_label_polygons, write_polygons
from rcr_sumo.maps.nets import NetFiles
from rcr_sumo.sumo_tools import run_program, sumo_home

OSM_ATTRIBUTION = (
    "Map data (c) OpenStreetMap contributors, licensed under the Open Database License "
    "(ODbL) 1.0, https://www.openstreetmap.org/copyright. The SUMO net and polygons in this "
    "folder are derived from it and are themselves under the ODbL.\n"
    "Credit: \u00a9 OpenStreetMap contributors (ODbL)\n"
)
GRID_ATTRIBUTION = (
    "Synthetic grid built by rcr-sumo with SUMO's netgenerate; no third-party data.\n"
)
OPENDRIVE_ATTRIBUTION = (
    "OpenDRIVE map; check its licence (give it with --license-file and --credit).\n"
)

# Bytes read to recognise a file's format: XML roots and the PBF header block come early.
_SNIFF_BYTES = 4096
# Edges allowing only these vehicle classes are dropped from OSM nets.
_RAIL_VCLASSES = "rail,rail_urban,rail_electric,rail_fast,subway,lightrail,cityrail,tram,cable_car"
_SUPPORTED = "an OpenStreetMap file (.osm, .osm.gz, .osm.pbf) or an OpenDRIVE file (.xodr)"


@dataclass(frozen=True)
class NetStats:
    """What a converted net contains; the counts a usable pedestrian net needs."""

    edges: int  # normal edges (streets and footways), not internal/crossing/walking areas
    sidewalk_lanes: int  # lanes that allow pedestrians only
    crossings: int
    walking_areas: int
    grass_polygons: int
    building_polygons: int
    width_m: float
    height_m: float

    def summary(self) -> str:
        return (
            f"{self.edges} edges, {self.sidewalk_lanes} sidewalk lanes, {self.crossings} "
            f"crossings, {self.walking_areas} walking areas, {self.grass_polygons} grass and "
            f"{self.building_polygons} building polygons, {self.width_m:.0f} m x "
            f"{self.height_m:.0f} m"
        )


@dataclass(frozen=True)
class ConversionResult:
    files: NetFiles
    stats: NetStats
    seconds: float
    warnings: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------- input formats


def _read_head(path: Path, compressed: bool) -> bytes:
    try:
        if compressed:
            with gzip.open(path, "rb") as stream:
                return stream.read(_SNIFF_BYTES)
        with open(path, "rb") as stream:
            return stream.read(_SNIFF_BYTES)
    except (OSError, EOFError) as error:  # gzip raises BadGzipFile (an OSError) on non-gzip
        raise InputError(f"cannot read {path}: {error}; give {_SUPPORTED}") from error


def input_kind(path: Path) -> str:
    """``'osm'``, ``'osm.gz'``, ``'pbf'`` or ``'xodr'``, checked against the file's content."""
    if not path.exists():
        raise InputError(f"{path} does not exist; give {_SUPPORTED}")
    if not path.is_file():
        raise InputError(f"{path} is not a file; give {_SUPPORTED}")
    name = path.name.lower()
    if name.endswith(".pbf"):
        kind, marker = "pbf", b"OSMHeader"
    elif name.endswith((".osm.gz", ".osm.xml.gz")):
        kind, marker = "osm.gz", b"<osm"
    elif name.endswith((".osm", ".osm.xml")):
        kind, marker = "osm", b"<osm"
    elif name.endswith(".xodr"):
        kind, marker = "xodr", b"<OpenDRIVE"
    else:
        raise InputError(f"{path} has an unsupported file type; give {_SUPPORTED}")
    if marker not in _read_head(path, compressed=kind == "osm.gz"):
        what = "OpenDRIVE" if kind == "xodr" else "OpenStreetMap"
        raise InputError(
            f"{path} is not an {what} file (its content does not start like one); give {_SUPPORTED}"
        )
    return kind


# --------------------------------------------------------------------------- staging


def _check_target(target: Path, force: bool) -> None:
    if target.name in ("", ".", ".."):
        raise InputError(f"output {str(target)!r} names no folder; give e.g. -o nets/mytown")
    if target.exists() and not target.is_dir():
        raise InputError(f"output {target} exists and is not a folder; choose another -o")
    if target.is_dir() and any(target.iterdir()) and not force:
        raise InputError(f"output folder {target} exists; pass --force to replace it")


def _replace_folder(staging: Path, target: Path) -> None:
    """Move ``staging`` to ``target``; an old ``target`` is kept until the move succeeded."""
    backup = None
    if target.exists():
        backup = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        backup.rmdir()  # only its unique name is wanted
        os.replace(target, backup)
    try:
        os.replace(staging, target)
    except OSError:
        if backup is not None:
            os.replace(backup, target)
        raise
    if backup is not None:
        shutil.rmtree(backup, ignore_errors=True)


@contextmanager
def staged_folder(target: Path, force: bool) -> Iterator[Path]:
    """A temp folder beside ``target``; renamed to ``target`` if the block ends without error."""
    _check_target(target, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    try:
        yield staging
        # mkdtemp makes the folder private (0700); a net folder is ordinary shared data.
        staging.chmod(0o755)
        _replace_folder(staging, target)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)


# --------------------------------------------------------------------------- net checks


def net_stats(net_path: Path, poly_path: Path | None = None) -> NetStats:
    """Count a net's pedestrian infrastructure and its label polygons.

    The net is streamed, not read with sumolib: on a 9 x 8 km town sumolib's objects took
    25 s and 230 MB per reading, for counts a single pass over the XML gives (the same
    counts: lanes of normal edges whose sumolib permissions are ``{"pedestrian"}``).
    """
    counts = _count_net(net_path)
    polygons = read_label_polygons(poly_path) if poly_path and poly_path.exists() else []
    return NetStats(
        **counts,
        grass_polygons=sum(p.type == "grass" for p in polygons),
        building_polygons=sum(p.type == "building" for p in polygons),
    )


def _open_net(net_path: Path):
    return gzip.open(net_path, "rb") if net_path.name.endswith(".gz") else open(net_path, "rb")


def _count_net(net_path: Path) -> dict:
    """Edges, sidewalk lanes, crossings, walking areas and size of a SUMO net, in one pass."""
    from sumolib.net.lane import get_allowed  # sumolib's own reading of allow/disallow

    functions: dict[str, int] = {}
    sidewalks = 0
    boundary = None
    function = None
    depth = 0
    try:
        with _open_net(net_path) as stream:
            events = ElementTree.iterparse(stream, events=("start", "end"))
            _, root = next(events)
            for event, element in events:
                if event == "end":
                    depth -= 1
                    if depth == 0:
                        root.clear()  # done with this top-level element: keep memory flat
                    continue
                depth += 1
                if element.tag == "edge":
                    function = element.get("function", "")
                    functions[function] = functions.get(function, 0) + 1
                elif element.tag == "lane" and function == "":
                    allowed = get_allowed(element.get("allow"), element.get("disallow"))
                    sidewalks += allowed == {"pedestrian"}
                elif element.tag == "location":
                    boundary = element.get("convBoundary")
    except (OSError, EOFError, ElementTree.ParseError, StopIteration) as error:
        raise ConversionError(f"cannot read the converted net {net_path}: {error}") from error
    if boundary is None:
        raise ConversionError(f"cannot read the converted net {net_path}: it has no <location>")
    xmin, ymin, xmax, ymax = (float(value) for value in boundary.split(","))
    return {
        "edges": functions.get("", 0),
        "sidewalk_lanes": sidewalks,
        "crossings": functions.get("crossing", 0),
        "walking_areas": functions.get("walkingarea", 0),
        "width_m": xmax - xmin,
        "height_m": ymax - ymin,
    }


def with_polygons(stats: NetStats, poly_path: Path) -> NetStats:
    """``stats`` with the polygon counts of ``poly_path`` (the net is not read again)."""
    polygons = read_label_polygons(poly_path) if poly_path.exists() else []
    return replace(
        stats,
        grass_polygons=sum(p.type == "grass" for p in polygons),
        building_polygons=sum(p.type == "building" for p in polygons),
    )


def require_pedestrian_net(stats: NetStats, source: str) -> list[str]:
    """Raise if the net has nowhere to walk; return warnings for a thin pedestrian net."""
    if stats.sidewalk_lanes == 0 and stats.walking_areas == 0:
        raise ConversionError(
            f"the net has no pedestrian infrastructure (no sidewalks, crossings or walking "
            f"areas) after converting {source}; choose an area with streets or footways "
            "(motorways and tracks get no sidewalks)"
        )
    warnings = []
    if stats.crossings == 0:
        warnings.append(
            f"the net from {source} has no crossings: roads can be crossed off crosswalks only"
        )
    return warnings


# --------------------------------------------------------------------------- programs


def _typemap(name: str) -> Path:
    path = sumo_home() / "data" / "typemap" / name
    if not path.is_file():
        raise ConversionError(
            f"SUMO typemap {name} not found in {path.parent}; reinstall eclipse-sumo"
        )
    return path


def project_polytypes() -> Path:
    """rcr-sumo's own polyconvert typemap (grass and building only)."""
    return Path(__file__).resolve().parents[1] / "data" / "polytypes.typ.xml"


def osm_netconvert_args(osm_name: str, net_name: str, box: LonLatBox | None = None) -> list[str]:
    """netconvert for OSM: guessed sidewalks, crossings, walking areas and joined signals.

    Never ``--osm.crossings``: it segfaults SUMO 1.28 on real extracts (SOURCES.md).
    """
    typemaps = ",".join(
        str(_typemap(name))
        for name in ("osmNetconvert.typ.xml", "osmNetconvertPedestrians.typ.xml")
    )
    args = [
        "netconvert",
        "--osm-files", osm_name,
        "--type-files", typemaps,
        "--sidewalks.guess",
        "--crossings.guess",
        "--walkingareas",
        "--tls.guess-signals",
        "--tls.join",
        # Railways (subway tunnels, tram tracks) are not ground a pedestrian meets on the
        # surface; left in, a subway tunnel would be rasterised as road across blocks.
        "--remove-edges.by-vclass", _RAIL_VCLASSES,
        "--output-file", net_name,
    ]  # fmt: skip
    if box is not None:
        # The osmium step clips network ways at the box already; this keeps netconvert to it.
        args += ["--keep-edges.in-geo-boundary", box.as_option()]
    return args


def opendrive_netconvert_args(xodr_path: Path, net_name: str) -> list[str]:
    """netconvert for OpenDRIVE: keep every lane (else sidewalks vanish), guess crossings."""
    typemaps = ",".join(
        str(_typemap(name))
        for name in ("opendriveNetconvert.typ.xml", "opendriveNetconvertPedestrians.typ.xml")
    )
    return [
        "netconvert",
        "--opendrive-files", str(xodr_path),
        "--opendrive.import-all-lanes",
        "--type-files", typemaps,
        "--crossings.guess",
        "--walkingareas",
        "--output-file", net_name,
    ]  # fmt: skip


def crop_net_args(full_net_name: str, bbox: str, net_name: str) -> list[str]:
    """netconvert re-reading a net to keep the edges in ``bbox`` (x/y metres of that net).

    A second pass because netconvert ignores ``--keep-edges.in-boundary`` while importing
    OpenDRIVE (SUMO 1.28: every edge survived any box).
    """
    return [
        "netconvert",
        "--sumo-net-file", full_net_name,
        "--keep-edges.in-boundary", bbox,
        "--output-file", net_name,
    ]  # fmt: skip


def polyconvert_args(osm_name: str, net_name: str, poly_name: str, prune: bool) -> list[str]:
    """polyconvert with our typemap; ``--net-file`` puts polygons in the net's x/y frame.

    ``prune`` drops polygons outside the net's boundary (used after cropping).
    """
    args = [
        "polyconvert",
        "--osm-files", osm_name,
        "--net-file", net_name,
        "--type-file", str(project_polytypes()),
        "--discard",  # import only the types our typemap lists
        "--output-file", poly_name,
    ]  # fmt: skip
    return args + (["--prune.in-net"] if prune else [])


def _run_in(folder: Path, args: list[str], what: str) -> None:
    run_program(args, error_type=ConversionError, what=what, cwd=folder)


# --------------------------------------------------------------------------- source files


def _copy_source(source: Path, staging: Path, attribution: str, license_file: Path | None) -> None:
    folder = staging / "source"
    folder.mkdir()
    shutil.copyfile(source, folder / source.name)
    if license_file is not None:
        shutil.copyfile(license_file, folder / license_file.name)
    (folder / "ATTRIBUTION").write_text(f"Source: {source.name}\n{attribution}", encoding="utf-8")


def _check_optional_file(path: Path | None, option: str) -> None:
    if path is not None and not path.is_file():
        raise InputError(f"{option} {path} does not exist; give the licence text file")


# --------------------------------------------------------------------------- conversions


def convert_town(
    source: str | Path,
    target: str | Path,
    *,
    bbox: str | None = None,
    clip_to_bounds: bool = True,
    force: bool = False,
    license_file: str | Path | None = None,
    credit: str | None = None,
) -> ConversionResult:
    """Convert an OSM or OpenDRIVE file into net folder ``target`` (named after its folder).

    ``bbox`` crops: ``WEST,SOUTH,EAST,NORTH`` in degrees for OSM; ``XMIN,YMIN,XMAX,YMAX`` in
    the converted net's x/y metres for OpenDRIVE (netconvert ``--keep-edges.in-boundary``).
    Without it an OSM file is clipped to its own bounds, unless ``clip_to_bounds`` is False.
    """
    started = time.perf_counter()
    source, target = Path(source), Path(target)
    license_path = Path(license_file) if license_file is not None else None
    _check_optional_file(license_path, "--license-file")
    kind = input_kind(source)
    name = target.name
    with staged_folder(target, force) as staging:
        files = NetFiles.in_folder(staging, name)
        if kind == "xodr":
            stats, warnings = _convert_opendrive(source, staging, files, bbox)
            attribution = (credit + "\n") if credit else OPENDRIVE_ATTRIBUTION
        else:
            stats, warnings = _convert_osm(source, kind, staging, files, bbox, clip_to_bounds)
            attribution = OSM_ATTRIBUTION + (f"{credit}\n" if credit else "")
        _copy_source(source, staging, attribution, license_path)
    final = NetFiles.in_folder(target, name)
    return ConversionResult(final, stats, time.perf_counter() - started, warnings)


def _work_folder(staging: Path) -> Path:
    work = staging / "_work"
    work.mkdir()
    return work


def _convert_osm(
    source: Path,
    kind: str,
    staging: Path,
    files: NetFiles,
    bbox: str | None,
    clip_to_bounds: bool,
) -> tuple[NetStats, list[str]]:
    # --bbox, else the extract's own bounds: ways run on past them (see convert_osm).
    user_box = LonLatBox.parse(bbox) if bbox is not None else None
    box = user_box or (header_box(source, kind) if clip_to_bounds else None)
    work = _work_folder(staging)
    osm_xml = work / "town.osm"
    counts = write_osm_xml(source, kind, osm_xml, box)
    if counts.ways == 0:
        where = f" inside --bbox {bbox}" if bbox else ""
        raise InputError(
            f"{source} holds no ways{where} (no streets to convert); export an area with streets"
        )
    net_rel = os.path.relpath(files.net_path, work)
    try:
        _run_in(
            work,
            osm_netconvert_args(osm_xml.name, net_rel, user_box),
            f"converting {source.name} with netconvert",
        )
    except ConversionError as error:
        if "No nodes loaded" in str(error):  # ways, but none of them a street or footway
            raise ConversionError(
                f"{source} has no streets or footways netconvert can import ({error}); "
                "export an area with streets"
            ) from error
        raise
    stats = net_stats(files.net_path)
    warnings = require_pedestrian_net(stats, source.name)
    raw_poly = work / "raw.poly.xml"
    _run_in(
        work,
        polyconvert_args(osm_xml.name, net_rel, raw_poly.name, prune=box is not None),
        f"extracting green areas and buildings of {source.name} with polyconvert",
    )
    polygons = read_label_polygons(raw_poly)
    if polygons:
        write_polygons(files.poly_path, polygons)
    shutil.rmtree(work)
    return with_polygons(stats, files.poly_path), warnings


def _convert_opendrive(
    source: Path, staging: Path, files: NetFiles, bbox: str | None
) -> tuple[NetStats, list[str]]:
    if bbox is None:
        args = opendrive_netconvert_args(source.resolve(), files.net_path.name)
        _run_in(staging, args, f"converting {source.name} with netconvert")
    else:
        _check_xy_box(bbox)
        work = _work_folder(staging)
        full_name = "full.net.xml.gz"
        _run_in(
            work,
            opendrive_netconvert_args(source.resolve(), full_name),
            f"converting {source.name} with netconvert",
        )
        net_rel = os.path.relpath(files.net_path, work)
        _run_in(
            work,
            crop_net_args(full_name, bbox, net_rel),
            f"cropping {source.name} to --bbox {bbox}",
        )
        shutil.rmtree(work)
    stats = net_stats(files.net_path)
    # OpenDRIVE has no grass areas or buildings: no polygon file.
    return stats, require_pedestrian_net(stats, source.name)


def _check_xy_box(bbox: str) -> None:
    parts = bbox.split(",")
    try:
        xmin, ymin, xmax, ymax = (float(part) for part in parts)
    except ValueError:
        raise InputError(
            f"--bbox {bbox!r} must be four comma-separated numbers XMIN,YMIN,XMAX,YMAX (metres)"
        ) from None
    if not (xmin < xmax and ymin < ymax):
        raise InputError(f"--bbox {bbox!r} needs XMIN < XMAX and YMIN < YMAX")


def build_grid(
    target: str | Path, spec: GridSpec | None = None, *, force: bool = False
) -> ConversionResult:
    """Build the synthetic grid town (netgenerate + lawn and building polygons) into ``target``."""
    import sumolib

    spec = spec or GridSpec()

    started = time.perf_counter()
    target = Path(target)
    name = target.name
    with staged_folder(target, force) as staging:
        files = NetFiles.in_folder(staging, name)
        generate_grid_net(spec, staging, files.net_path.name)
        stats = net_stats(files.net_path)
        warnings = require_pedestrian_net(stats, "the grid")
        net = sumolib.net.readNet(str(files.net_path), withInternal=True)
        write_polygons(files.poly_path, grid_polygons(net))
        source = staging / "source"
        source.mkdir()
        (source / "ATTRIBUTION").write_text(GRID_ATTRIBUTION, encoding="utf-8")
        (source / "netgenerate.args").write_text(
            "\n".join(netgenerate_args(spec, files.net_path.name)) + "\n", encoding="utf-8"
        )
        stats = net_stats(files.net_path, files.poly_path)
    final = NetFiles.in_folder(target, name)
    return ConversionResult(final, stats, time.perf_counter() - started, warnings)
