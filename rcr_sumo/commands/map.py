"""``rcr-sumo map NET -o map.png``: rasterise a net and render its semantic map."""

from __future__ import annotations

import argparse
from pathlib import Path

from rcr_sumo.caches import add_cache_dir_option, cache_root
from rcr_sumo.commands.output_paths import check_output_file
from rcr_sumo.errors import InputError

HELP = "render the semantic map of a net (legend, scale bar) to a picture"

DEFAULT_RESOLUTION_M = 0.5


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
    from rcr_sumo.maps.nets import read_credit, resolve_net
    from rcr_sumo.maps.rasterise import cached_semantic_map, rasterise_net
    from rcr_sumo.maps.render import render_semantic_map

    if not args.resolution > 0:
        raise InputError(f"--resolution must be positive, got {args.resolution}")
    net_files = resolve_net(args.net)
    output = args.output or Path(f"{net_files.name}.png")
    check_output_file(output, "-o")
    if args.save_map:
        check_output_file(args.save_map, "--save-map")
    if args.no_cache:
        semantic = rasterise_net(net_files, args.resolution)
    else:
        semantic = cached_semantic_map(net_files, args.resolution, cache_root(args.cache_dir))
    render_semantic_map(semantic, output, credit=read_credit(net_files.folder))
    if args.save_map:
        semantic.save(args.save_map)
    areas = semantic.label_areas_m2()
    summary = ", ".join(
        f"{name} {area / 1e4:.2f} ha"
        for name, area in areas.items()
        if area > 0 and name != "unknown"
    )
    rows, cols = semantic.shape
    print(f"{net_files.name}: {cols} x {rows} cells of {semantic.resolution_m:g} m; {summary}")
    print(f"wrote {output}")
    return 0

