"""Town conversion: bad inputs fail cleanly, real towns convert, shipped nets are sound."""

from __future__ import annotations

import gzip
import subprocess
import sys
from pathlib import Path

import pytest

from rcr_sumo import cli
from rcr_sumo.errors import InputError
from rcr_sumo.maps import convert as convert_module
from rcr_sumo.maps.convert import build_grid, convert_town, net_stats
from rcr_sumo.maps.convert_polygons import read_label_polygons
from rcr_sumo.maps.nets import resolve_net
from tests.conftest import (
    NETS_DIR,
    REPO_ROOT,
    SHIPPED_NETS,
    TEST_DATA_DIR,
    shipped_net_files,
    shipped_source,
)

pytestmark = pytest.mark.sumo

# Real inputs, all in the repository (tests/data/README.md): the shipped nets' own sources
# and one plain-XML OpenStreetMap extract.
NYC_PBF = shipped_source("downtown", "nyc-lower-east-side.osm.pbf")
HOYERSWERDA_PBF = shipped_source("village", "hoyerswerda.osm.pbf")
TOWN10HD_XODR = shipped_source("town10hd", "Town10HD.xodr")
LAUFAMHOLZ_OSM = TEST_DATA_DIR / "nuremberg-laufamholz.osm"


def run_convert(argv: list[str], monkeypatch, capsys) -> tuple[int, str, str]:
    """Run ``rcr-sumo convert`` through the real ``cli.main`` (only the convert command)."""
    # Other subcommands belong to other stages; loading only ours keeps this test about it.
    monkeypatch.setattr(cli, "COMMANDS", {"convert": "convert"})
    code = cli.main(["convert", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_clean_failure(code: int, err: str, folder: Path, *needles: str) -> None:
    """One-line error, exit 2, no traceback, and nothing half-written left in ``folder``."""
    assert code == cli.EXIT_USER_ERROR
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], lines[0]
    leftovers = [p.name for p in folder.iterdir() if ".partial-" in p.name or ".old-" in p.name]
    assert leftovers == []


def write_osm(path: Path, body: str) -> Path:
    path.write_text(
        f'<?xml version="1.0" encoding="UTF-8"?>\n<osm version="0.6">\n{body}\n</osm>\n',
        encoding="utf-8",
    )
    return path


def line_of_nodes(count: int, highway: str) -> str:
    """OSM nodes along a 1 km east-west line and one way of kind ``highway`` through them."""
    nodes = "\n".join(
        f'<node id="{i + 1}" lat="51.0" lon="{14.0 + 0.0035 * i:.4f}"/>' for i in range(count)
    )
    refs = "".join(f'<nd ref="{i + 1}"/>' for i in range(count))
    return f'{nodes}\n<way id="100">{refs}<tag k="highway" v="{highway}"/></way>'


# ----------------------------------------------------------------------------- bad input


def test_missing_file(tmp_path, monkeypatch, capsys):
    code, _, err = run_convert([str(tmp_path / "nope.osm"), "-o", str(tmp_path / "out")],
                               monkeypatch, capsys)  # fmt: skip
    assert_clean_failure(code, err, tmp_path, "does not exist", ".osm.pbf")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("notes.osm", b"just some text, not a map\n", "is not an OpenStreetMap file"),
        ("town.osm.pbf", b"\x89PNG\r\n\x1a\n" + bytes(200), "is not an OpenStreetMap file"),
        ("town.osm.gz", b"plain text, not gzip", "cannot read"),
        ("town.xodr", b"<?xml version='1.0'?><osm/>", "is not an OpenDRIVE file"),
        ("picture.png", b"\x89PNG\r\n\x1a\n" + bytes(200), "unsupported file type"),
    ],
)
def test_not_a_map(tmp_path, monkeypatch, capsys, name, content, needle):
    source = tmp_path / name
    source.write_bytes(content)
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, needle)
    assert not (tmp_path / "out").exists()


def test_malformed_osm_xml(tmp_path, monkeypatch, capsys):
    source = tmp_path / "broken.osm"
    source.write_text('<?xml version="1.0"?>\n<osm version="0.6">\n <node id="1" lat="5"\n <way')
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "not a readable OpenStreetMap file")


def test_truncated_pbf(tmp_path, monkeypatch, capsys):
    source = tmp_path / "cut.osm.pbf"
    source.write_bytes(NYC_PBF.read_bytes()[:20000])
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "not a readable OpenStreetMap file")
    assert not (tmp_path / "out").exists()


def test_empty_extract(tmp_path, monkeypatch, capsys):
    source = write_osm(tmp_path / "empty.osm", '<node id="1" lat="51.0" lon="14.0"/>')
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "holds no ways")


def test_unsorted_extract_with_bounds(tmp_path, monkeypatch, capsys):
    # Clipping to the bounds needs each way's nodes before it (osmium sort fixes the file).
    nodes, way = line_of_nodes(2, "residential").split("\n<way")
    bounds = '<bounds minlat="50.99" minlon="13.99" maxlat="51.01" maxlon="14.02"/>'
    source = write_osm(tmp_path / "unsorted.osm", f"{bounds}\n<way{way}\n{nodes}")
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "is not sorted", "osmium sort")


def test_extract_without_streets(tmp_path, monkeypatch, capsys):
    # Ways, but only a building: netconvert finds no nodes to build a net from.
    body = (
        '<node id="1" lat="51.0" lon="14.0"/><node id="2" lat="51.0" lon="14.001"/>'
        '<node id="3" lat="51.001" lon="14.001"/>'
        '<way id="10"><nd ref="1"/><nd ref="2"/><nd ref="3"/><nd ref="1"/>'
        '<tag k="building" v="yes"/></way>'
    )
    source = write_osm(tmp_path / "house.osm", body)
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "no streets or footways")


def test_extract_without_pedestrian_ways(tmp_path, monkeypatch, capsys):
    # A motorway: netconvert makes a net, but sidewalks are never guessed on motorways.
    source = write_osm(tmp_path / "motorway.osm", line_of_nodes(4, "motorway"))
    code, _, err = run_convert([str(source), "-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "the net has no pedestrian infrastructure")
    assert not (tmp_path / "out").exists()


def test_netconvert_crash_keeps_old_output(tmp_path, monkeypatch, capsys):
    """A segfaulting netconvert is one error line, and the previous net folder survives."""
    source = write_osm(tmp_path / "street.osm", line_of_nodes(4, "residential"))
    out = tmp_path / "out"
    out.mkdir()
    (out / "out.net.xml.gz").write_bytes(b"old")
    crash = [sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"]
    monkeypatch.setattr(convert_module, "osm_netconvert_args", lambda *args: crash)
    code, _, err = run_convert([str(source), "-o", str(out), "--force"], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "crashed")
    assert (out / "out.net.xml.gz").read_bytes() == b"old"


def test_existing_output_needs_force(tmp_path, monkeypatch, capsys):
    out = tmp_path / "grid"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    code, _, err = run_convert(["--grid", "-o", str(out)], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "--force")
    assert (out / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize("bbox", ["1,2,3", "a,b,c,d", "14.3,51.0,14.2,51.1", "200,0,210,10"])
def test_bad_bbox(tmp_path, monkeypatch, capsys, bbox):
    source = write_osm(tmp_path / "street.osm", line_of_nodes(4, "residential"))
    code, _, err = run_convert(
        [str(source), "-o", str(tmp_path / "out"), f"--bbox={bbox}"], monkeypatch, capsys
    )
    assert_clean_failure(code, err, tmp_path, "--bbox")


def test_input_and_grid_are_exclusive(tmp_path, monkeypatch, capsys):
    code, _, err = run_convert(["-o", str(tmp_path / "out")], monkeypatch, capsys)
    assert_clean_failure(code, err, tmp_path, "either an INPUT file or --grid")


def test_unknown_net_name(tmp_path):
    with pytest.raises(InputError, match="no net 'atlantis'.*grid"):
        resolve_net("atlantis", NETS_DIR)


def test_build_nets_unknown_name():
    done = subprocess.run(
        [sys.executable, str(REPO_ROOT / "tools" / "build_nets.py"), "atlantis"],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    assert "unknown net 'atlantis'" in done.stderr and "Traceback" not in done.stderr


# ----------------------------------------------------------------------------- conversions


def test_small_street_converts(tmp_path):
    """A hand-written residential street: sidewalks guessed, folder complete."""
    source = write_osm(tmp_path / "street.osm", line_of_nodes(4, "residential"))
    result = convert_town(source, tmp_path / "street")
    assert result.stats.sidewalk_lanes > 0 and result.stats.walking_areas > 0
    assert result.files.net_path.is_file()
    assert (tmp_path / "street" / "source" / "street.osm").read_bytes() == source.read_bytes()
    attribution = (tmp_path / "street" / "source" / "ATTRIBUTION").read_text()
    assert "OpenStreetMap contributors" in attribution


def test_far_node_of_a_clipped_way_does_not_stretch_the_town(tmp_path):
    """An extract keeps a street whole past its <bounds>: the net is clipped to the bounds."""
    # A 1 km street inside the bounds whose way runs on to a node 20 km east (as in
    # north-bayreuth.osm.gz), and a building straddling the east border, kept whole.
    nodes, street = line_of_nodes(4, "residential").split("\n<way")
    nodes += '<node id="90" lat="51.0" lon="14.2900"/>'
    street = "<way" + street.replace('<tag k="highway"', '<nd ref="90"/><tag k="highway"')
    corners = [(51.00002, 14.011), (51.00002, 14.0125), (51.00004, 14.0125), (51.00004, 14.011)]
    nodes += "".join(
        f'<node id="{80 + i}" lat="{lat}" lon="{lon}"/>' for i, (lat, lon) in enumerate(corners)
    )
    building = '<way id="200">' + "".join(f'<nd ref="{80 + i}"/>' for i in (0, 1, 2, 3, 0))
    building += '<tag k="building" v="yes"/></way>'
    bounds = '<bounds minlat="50.998" minlon="13.999" maxlat="51.002" maxlon="14.012"/>'
    source = write_osm(tmp_path / "clipped.osm", f"{bounds}\n{nodes}\n{street}\n{building}")
    result = convert_town(source, tmp_path / "clipped")
    # the street reaches the east bound 0.012 deg (840 m) on; the far node is 20 km on
    assert 800 < result.stats.width_m < 900, result.stats
    assert result.stats.sidewalk_lanes > 0 and result.stats.building_polygons == 1
    # --whole-ways (how the shipped village was built) keeps the street to its far node
    whole = convert_town(source, tmp_path / "whole", clip_to_bounds=False)
    assert whole.stats.width_m > 19_000


def test_streamed_net_counts_are_sumolibs():
    """net_stats streams the XML; it counts what a sumolib reading of the net counts."""
    import sumolib

    files = shipped_net_files("village")
    stats = net_stats(files.net_path)
    net = sumolib.net.readNet(str(files.net_path), withInternal=True)
    edges = net.getEdges(withInternal=True)
    functions = [edge.getFunction() for edge in edges]
    normal = [edge for edge, function in zip(edges, functions, strict=True) if function == ""]
    sidewalks = [
        lane
        for edge in normal
        for lane in edge.getLanes()
        if lane.getPermissions() == {"pedestrian"}
    ]
    xmin, ymin, xmax, ymax = net.getBoundary()
    assert (stats.edges, stats.sidewalk_lanes) == (len(normal), len(sidewalks))
    assert (stats.crossings, stats.walking_areas) == (
        functions.count("crossing"),
        functions.count("walkingarea"),
    )
    assert (stats.width_m, stats.height_m) == (xmax - xmin, ymax - ymin)


def test_real_osm_extract(tmp_path, monkeypatch, capsys):
    source = LAUFAMHOLZ_OSM
    out = tmp_path / "laufamholz"
    code, stdout, err = run_convert([str(source), "-o", str(out)], monkeypatch, capsys)
    assert code == 0, err
    assert "wrote" in stdout
    files = resolve_net(out)
    stats = net_stats(files.net_path, files.poly_path)
    assert stats.sidewalk_lanes > 50 and stats.crossings > 20 and stats.walking_areas > 50
    assert stats.grass_polygons > 0 and stats.building_polygons > 100
    polygons = read_label_polygons(files.poly_path)
    assert {p.type for p in polygons} == {"grass", "building"}
    # polygons share the net's frame: their centres lie near the net, not at UTM coordinates
    centres_x = sorted(sum(x for x, _ in p.shape) / len(p.shape) for p in polygons)
    assert -200 < centres_x[len(centres_x) // 2] < stats.width_m + 200
    assert (out / "source" / source.name).stat().st_size == source.stat().st_size
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["laufamholz.net.xml.gz", "laufamholz.poly.xml.gz", "source"]
    )


def test_bbox_crop_osm(tmp_path):
    full = net_stats(shipped_net_files("village").net_path)
    box = "14.245,51.435,14.250,51.438"  # about 350 m x 330 m of Hoyerswerda's centre
    result = convert_town(HOYERSWERDA_PBF, tmp_path / "crop", bbox=box)
    assert 0 < result.stats.edges < full.edges / 4
    # streets crossing the border are kept whole, so allow some overhang
    assert result.stats.width_m < 1000 and result.stats.height_m < 1000
    assert result.stats.sidewalk_lanes > 0


def test_bbox_crop_opendrive(tmp_path):
    result = convert_town(TOWN10HD_XODR, tmp_path / "t10", bbox="0,0,100,100")
    full = net_stats(shipped_net_files("town10hd").net_path)
    assert 0 < result.stats.edges < full.edges
    assert result.stats.crossings > 0


def test_grid_build_reproduces_shipped_grid(tmp_path, monkeypatch, capsys):
    """The documented command, run again, gives the shipped grid's edges and polygons."""
    import sumolib

    out = tmp_path / "grid"
    code, _, err = run_convert(["--grid", "-o", str(out)], monkeypatch, capsys)
    assert code == 0, err
    rebuilt, shipped = resolve_net(out), shipped_net_files("grid")

    def edge_ids(path: Path) -> list[str]:
        net = sumolib.net.readNet(str(path), withInternal=True)
        return sorted(edge.getID() for edge in net.getEdges(withInternal=True))

    assert edge_ids(rebuilt.net_path) == edge_ids(shipped.net_path)
    rebuilt_polygons = read_label_polygons(rebuilt.poly_path)
    assert len(rebuilt_polygons) == len(read_label_polygons(shipped.poly_path))
    # polygon files are written reproducibly: byte for byte the same
    assert gzip.decompress(rebuilt.poly_path.read_bytes()) == gzip.decompress(
        shipped.poly_path.read_bytes()
    )


def test_grid_has_every_label(tmp_path):
    result = build_grid(tmp_path / "g")
    stats = result.stats
    assert stats.edges == 48 and stats.sidewalk_lanes == 48  # 4x4 junctions, one sidewalk each
    assert stats.crossings > 0 and stats.walking_areas > 0
    assert stats.grass_polygons >= 9 and stats.building_polygons >= 1


# ----------------------------------------------------------------------------- shipped nets


@pytest.mark.parametrize("name", SHIPPED_NETS)
def test_shipped_net_is_a_pedestrian_town(name):
    files = shipped_net_files(name)
    stats = net_stats(files.net_path, files.poly_path)
    assert stats.sidewalk_lanes > 0, f"{name}: no sidewalks"
    assert stats.crossings > 0, f"{name}: no crossings"
    assert stats.walking_areas > 0, f"{name}: no walking areas"
    if name != "town10hd":  # OpenDRIVE carries no green areas
        assert stats.grass_polygons > 0, f"{name}: no grass polygons"
    assert (files.folder / "source" / "ATTRIBUTION").is_file()
    assert name in (NETS_DIR / "README.md").read_text()


def test_shipped_sources_and_licences():
    assert HOYERSWERDA_PBF.is_file() and NYC_PBF.is_file() and TOWN10HD_XODR.is_file()
    # CARLA's MIT licence, shipped with the town: its grant and the copyright holder
    carla_licence = shipped_source("town10hd", "LICENSE-CARLA-MAPS.txt").read_text()
    assert "MIT license" in carla_licence and "Permission is hereby granted" in carla_licence
    assert "Computer Vision Center (CVC)" in carla_licence
    assert "CARLA" in (NETS_DIR / "town10hd" / "source" / "ATTRIBUTION").read_text()


def test_shipped_grid_has_signalised_crossings():
    """The grid is the fixture for waiting at pedestrian lights: its junctions have lights."""
    import sumolib

    path = str(shipped_net_files("grid").net_path)
    net = sumolib.net.readNet(path, withInternal=True, withPedestrianConnections=True)
    lights = net.getTrafficLights()
    assert len(lights) >= 4
    crossing_links = [
        lane.getID()
        for light in lights
        for connections in light.getLinks().values()
        for in_lane, out_lane, _ in connections
        for lane in (in_lane, out_lane)
        if lane.getEdge().getFunction() == "crossing"
    ]
    assert crossing_links, "pedestrian crossings must be controlled by the lights"
