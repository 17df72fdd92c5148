"""Big towns within a memory budget: parts at full resolution, overviews that fit."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.maps import overview
from rcr_sumo.maps.rasterise import cached_semantic_map, load_elements, rasterise_net
from rcr_sumo.maps.render import label_counts
from tests.conftest import REPO_ROOT, shipped_net_files


@pytest.fixture(scope="module")
def grid_elements():
    return load_elements(shipped_net_files("grid"))


def test_a_part_is_the_same_cells_as_the_whole_map(grid_elements):
    net_files = shipped_net_files("grid")
    whole = rasterise_net(net_files, 0.5)
    box = overview.XYBox(93.3, -2.6, 171.1, 60.4)  # a junction and its crossings, off-grid
    part = overview.part_map(net_files, grid_elements, box, 0.5)
    assert set(np.unique(part.labels)) >= {1, 2, 3}  # sidewalk, crosswalk, road
    # the part's cells are cells of the whole map: the same origin lattice
    row, col = whole.cell_of(part.origin_xy_m[0] + 0.25, part.origin_xy_m[1] + 0.25)
    assert whole.cell_centre(row, col) == pytest.approx(part.cell_centre(0, 0))
    rows, cols = part.shape
    np.testing.assert_array_equal(part.labels, whole.labels[row : row + rows, col : col + cols])
    assert part.metadata["bbox_m"] == [93.3, -2.6, 171.1, 60.4]


def test_the_whole_map_is_the_rasterisers_and_shares_its_cache(tmp_path, grid_elements):
    net_files = shipped_net_files("grid")
    drawn = overview.whole_town_map(net_files, grid_elements, 2.0, tmp_path)
    expected = rasterise_net(net_files, 2.0)
    np.testing.assert_array_equal(drawn.labels, expected.labels)
    np.testing.assert_array_equal(drawn.segments, expected.segments)
    assert drawn.metadata == expected.metadata and drawn.origin_xy_m == expected.origin_xy_m
    # an episode's cached_semantic_map finds the map drawn here (no second rasterisation)
    assert list(tmp_path.iterdir()) and len(list(tmp_path.iterdir())) == 1
    again = cached_semantic_map(net_files, 2.0, cache_dir=tmp_path)
    assert len(list(tmp_path.iterdir())) == 1
    np.testing.assert_array_equal(again.labels, drawn.labels)


def test_the_resolution_is_the_finest_that_fits(grid_elements):
    town = overview.town_area(grid_elements)
    fine = overview.raster_bytes(grid_elements, town, 0.5)
    assert overview.fitting_resolution(grid_elements, town, 0.5, fine) == 0.5
    assert overview.fitting_resolution(grid_elements, town, 0.5, fine - 1) == 1.0
    coarse = overview.raster_bytes(grid_elements, town, 2.0)
    assert overview.fitting_resolution(grid_elements, town, 0.5, coarse) == 2.0
    assert overview.fitting_resolution(grid_elements, town, 0.5, 10) is None
    assert overview.resolution_ladder(0.5)[:6] == [0.5, 1.0, 2.0, 2.5, 5.0, 10.0]


def test_label_counts_band_by_band_equal_bincount():
    labels = np.random.default_rng(3).integers(0, 6, size=(2500, 37), dtype=np.uint8)
    np.testing.assert_array_equal(label_counts(labels), np.bincount(labels.ravel(), minlength=6))


@pytest.mark.parametrize(
    ("bbox", "needle"),
    [
        ("5000,5000,5100,5100", "lies outside the net, whose map covers x"),
        ("100,100,50,200", "needs XMIN < XMAX and YMIN < YMAX"),
        ("0,0,ten,10", "must be four comma-separated numbers XMIN,YMIN,XMAX,YMAX"),
        ("0,0,10", "must be four comma-separated numbers"),
        ("0,0,nan,10", "must be four comma-separated numbers"),
    ],
)
def test_a_bad_bbox_is_one_line(tmp_path, capsys, bbox, needle):
    picture = tmp_path / "m.png"
    grid = str(shipped_net_files("grid").folder)
    assert main(["map", grid, "-o", str(picture), "--bbox", bbox]) == EXIT_USER_ERROR
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rcr-sumo map: error: --bbox"), err
    assert needle in err[0]
    assert not picture.exists()


# The map command in a fresh process, reporting its own peak resident memory: VmHWM, not
# ru_maxrss, which a child inherits from its parent (here pytest) across fork and exec.
PEAK_OF_MAP = """
import re, sys
from pathlib import Path
from rcr_sumo.cli import main
code = main(sys.argv[1:])
status = Path("/proc/self/status").read_text()
print("peak_mb", int(re.search(r"VmHWM:\\s+(\\d+) kB", status).group(1)) / 1024)
sys.exit(code)
"""


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="needs Linux's /proc")
def test_an_overview_keeps_within_the_memory_budget(tmp_path):
    """The grid at 5 cm is 41 million cells (about 250 MB of raster): over a 350 MB budget
    once Python, the net and drawing are counted, so it is drawn coarser, within it.

    Drawn at 5 cm regardless (a budget of 100 GB) it peaked at 404 MB, and before this
    command had a budget (matplotlib given every cell) at 2.9 GB.
    """
    budget_mb = 350
    argv = ["map", str(shipped_net_files("grid").folder), "-o", str(tmp_path / "g.png")]
    argv += ["--resolution", "0.05", "--memory-mb", str(budget_mb), "--no-cache"]
    run = subprocess.run(
        [sys.executable, "-c", PEAK_OF_MAP, *argv],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    # 0.1 m (or 0.2 m where Python itself takes more): a step of the ladder, not 0.05 m
    chosen = re.search(r"drawing an overview at ([0-9.]+) m cells", run.stdout)
    assert chosen and float(chosen.group(1)) in (0.1, 0.2), run.stdout
    assert f"cells of {chosen.group(1)} m" in run.stdout
    peak_mb = float(run.stdout.split("peak_mb")[-1])
    assert peak_mb < budget_mb, run.stdout
