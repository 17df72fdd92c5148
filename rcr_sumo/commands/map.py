"""``rcr-sumo map NET -o map.png``: rasterise a net and render its semantic map.

A big town is drawn within ``--memory-mb``: what the process holds after reading the net
(measured: its resident memory), plus the raster (estimated, see
:mod:`rcr_sumo.maps.overview`), plus drawing it (measured once, :data:`DRAWING_MB`), must
fit; if the raster at ``--resolution`` does not, a coarser overview is drawn and the
chosen resolution printed. ``--bbox`` draws a part of the town at ``--resolution``.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
from pathlib import Path

from rcr_sumo.caches import add_cache_dir_option, cache_root
from rcr_sumo.commands.output_paths import check_output_file
from rcr_sumo.errors import InputError

HELP = "render the semantic map of a net (legend, scale bar) to a picture"

DEFAULT_RESOLUTION_M = 0.5
DEFAULT_MEMORY_MB = 1500
# Drawing and saving the picture: matplotlib with MAX_DRAWN_CELLS^2 cells drawn added at
# most 125 MB on a 4000 x 4000 map (BENCHMARKS.md, issue 21); with a margin.
DRAWING_MB = 200


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("net", help="net folder (nets/NAME), a .net.xml[.gz] file, or a net name")
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        default=None,
        help="picture to write (default: NAME.png in the current folder)",
    )
    parser.add_argument(
        "--resolution",
        type=float,
        default=DEFAULT_RESOLUTION_M,
        metavar="M",
        help=f"cell size in metres (default {DEFAULT_RESOLUTION_M})",
    )
    parser.add_argument(
        "--memory-mb",
        type=float,
        default=DEFAULT_MEMORY_MB,
        metavar="MB",
        help=f"memory budget; a town too big for it at --resolution is drawn coarser "
        f"(default {DEFAULT_MEMORY_MB})",
    )
    parser.add_argument(
        "--bbox",
        default=None,
        metavar="XMIN,YMIN,XMAX,YMAX",
        help="draw only this part of the net (x/y metres of the net) at --resolution; "
        "write --bbox=-10,0,200,100 when XMIN is negative",
    )
    parser.add_argument(
        "--save-map",
        type=Path,
        default=None,
        metavar="FILE.npz",
        help="also save the semantic map (labels + metadata) to this file",
    )
    parser.add_argument(
        "--no-cache",
        action="store_true",
        help="rasterise again even if a cached semantic map is up to date",
    )
    add_cache_dir_option(parser)


def run(args: argparse.Namespace) -> int:
    # Imported here so that building the CLI parser stays cheap.
    from rcr_sumo.maps import overview
    from rcr_sumo.maps.nets import read_credit, resolve_net
    from rcr_sumo.maps.rasterise import load_elements
    from rcr_sumo.maps.render import render_semantic_map

    if not args.resolution > 0:
        raise InputError(f"--resolution must be positive, got {args.resolution}")
    if not args.memory_mb > 0:
        raise InputError(f"--memory-mb must be positive, got {args.memory_mb}")
    bbox = overview.XYBox.parse(args.bbox) if args.bbox is not None else None
    net_files = resolve_net(args.net)
    output = args.output or Path(f"{net_files.name}.png")
    check_output_file(output, "-o")
    if args.save_map:
        check_output_file(args.save_map, "--save-map")
    elements = load_elements(net_files)
    town = overview.town_area(elements)
    area = overview.part_of_town(town, bbox, args.bbox) if bbox else town
    resolution_m = _resolution_within_budget(args, elements, area, net_files.name)
    if bbox is not None:
        semantic = overview.part_map(net_files, elements, area, resolution_m)
    else:
        cache = None if args.no_cache else cache_root(args.cache_dir)
        semantic = overview.whole_town_map(net_files, elements, resolution_m, cache)
    del elements  # the raster is drawn from now on
    render_semantic_map(semantic, output, credit=read_credit(net_files.folder))
    if args.save_map:
        semantic.save(args.save_map)
    _print_summary(net_files.name, semantic, bbox is not None)
    print(f"wrote {output}")
    return 0


def resident_memory_mb() -> float:
    """This process's resident memory now: what it holds before the raster is made.

    Linux's /proc; elsewhere the peak so far (ru_maxrss, kilobytes on Linux, bytes on
    macOS), which can only overstate it. Not ru_maxrss on Linux: a child process inherits
    its parent's peak across fork and exec, so in a worker it says nothing about the map.
    """
    try:
        resident_pages = int(Path("/proc/self/statm").read_text().split()[1])
        return resident_pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / 2**20 if sys.platform == "darwin" else peak / 1024


def _resolution_within_budget(args, elements, area, name: str) -> float:
    """``--resolution`` if its raster fits the budget left after reading the net, else the
    finest coarser one that does (printed); an error if none does."""
    from rcr_sumo.maps import overview

    used_mb = resident_memory_mb() + DRAWING_MB
    available = (args.memory_mb - used_mb) * 2**20
    resolution_m = overview.fitting_resolution(elements, area, args.resolution, available)
    if resolution_m is None:
        raise InputError(
            f"--memory-mb {args.memory_mb:g} is too small for {name}: reading the net and "
            f"drawing take about {used_mb:.0f} MB; give more"
        )
    if resolution_m != args.resolution:
        needed_mb = overview.raster_bytes(elements, area, args.resolution) / 2**20
        part = "a part" if args.bbox else "an overview"
        print(
            f"{name}: the map at {args.resolution:g} m needs about {needed_mb:.0f} MB, more "
            f"than --memory-mb {args.memory_mb:g} leaves after reading the net "
            f"({used_mb:.0f} MB with drawing): drawing {part} at {resolution_m:g} m cells"
            + ("" if args.bbox else "; --bbox draws a part at full resolution"),
        )
    return resolution_m


def _print_summary(name: str, semantic, is_part: bool) -> None:
    from rcr_sumo.maps.render import label_counts
    from rcr_sumo.maps.semantic_map import Label

    # label_counts, not SemanticMap.label_areas_m2: the same areas, without copying the grid
    cell_m2 = semantic.resolution_m**2
    summary = ", ".join(
        f"{Label(value).key} {count * cell_m2 / 1e4:.2f} ha"
        for value, count in enumerate(label_counts(semantic.labels))
        if count > 0 and value != Label.UNKNOWN
    )
    rows, cols = semantic.shape
    xmin, ymin, xmax, ymax = semantic.bounds_m
    where = f" of x {xmin:g}..{xmax:g} m, y {ymin:g}..{ymax:g} m" if is_part else ""
    summary = summary or "no mapped ground"
    print(f"{name}: {cols} x {rows} cells of {semantic.resolution_m:g} m{where}; {summary}")
