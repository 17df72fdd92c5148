"""``rcr-sumo convert``: a town file (OSM, OpenDRIVE) or the synthetic grid -> a net folder."""

from __future__ import annotations

import argparse
import sys

from rcr_sumo.commands.output_paths import check_output_folder
from rcr_sumo.errors import InputError

HELP = (
    "Convert an OpenStreetMap (.osm, .osm.gz, .osm.pbf) or OpenDRIVE (.xodr) town, or build "
    "the synthetic grid (--grid), into a net folder with sidewalks, crossings, walking areas "
    "and grass/building polygons."
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", nargs="?", help="OSM or OpenDRIVE file (omit with --grid)")
    parser.add_argument(
        "-o", "--output", required=True, help="net folder to write, e.g. nets/village"
    )
    parser.add_argument(
        "--grid", action="store_true", help="build the synthetic grid town with netgenerate"
    )
    parser.add_argument("--grid-junctions", type=int, default=4, help="junctions per side (4)")
    parser.add_argument(
        "--grid-block-m", type=float, default=100.0, help="block length in metres (100)"
    )
    parser.add_argument(
        "--bbox",
        help="crop: WEST,SOUTH,EAST,NORTH in degrees for OSM; XMIN,YMIN,XMAX,YMAX in the "
        "net's metres for OpenDRIVE",
    )
    parser.add_argument(
        "--whole-ways",
        action="store_true",
        help="OSM: keep ways whole past the extract's own bounds instead of clipping them "
        "there (how nets were converted before; the shipped village is built so)",
    )
    parser.add_argument("--force", action="store_true", help="replace an existing output folder")
    parser.add_argument("--license-file", help="licence text to copy into OUTPUT/source/")
    parser.add_argument("--credit", help="credit line for OUTPUT/source/ATTRIBUTION")


def run(args: argparse.Namespace) -> int:
    # Imported here so that building the CLI parser stays cheap.
    from rcr_sumo.maps.convert import build_grid, convert_town
    from rcr_sumo.maps.convert_grid import GridSpec

    if args.grid == (args.input is not None):
        raise InputError("give either an INPUT file or --grid (not both, not neither)")
    check_output_folder(args.output, "-o")
    if args.grid:
        if args.bbox is not None:
            raise InputError("--bbox does not apply to --grid; choose --grid-junctions instead")
        if args.whole_ways:
            raise InputError("--whole-ways applies to OpenStreetMap input, not to --grid")
        spec = GridSpec(junctions=args.grid_junctions, block_length_m=args.grid_block_m)
        result = build_grid(args.output, spec, force=args.force)
    else:
        result = convert_town(
            args.input,
            args.output,
            bbox=args.bbox,
            clip_to_bounds=not args.whole_ways,
            force=args.force,
            license_file=args.license_file,
            credit=args.credit,
        )
    for warning in result.warnings:
        print(f"rcr-sumo convert: warning: {warning}", file=sys.stderr)
    print(f"wrote {result.files.folder}: {result.stats.summary()} ({result.seconds:.1f} s)")
    return 0
