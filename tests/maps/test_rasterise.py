"""The rasteriser against exact geometry: polygon fills, labels of real nets, caching."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from rcr_sumo.errors import MapError
from rcr_sumo.maps.nets import resolve_net
from rcr_sumo.maps.rasterise import (
    PAINT_ORDER,
    Grid,
    MapElement,
    cached_semantic_map,
    lane_label,
    load_elements,
    polygon_cells,
    rasterise_elements,
    rasterise_net,
    read_net,
    roads_over_footways,
    source_digest,
)
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.maps.vehicle_classes import ROAD_VEHICLE_CLASSES
from tests.conftest import SHIPPED_NETS, shipped_net_files

# --- the scanline fill against shapely ----------------------------------------------------


def _mask_by_shapely(geometry, grid: Grid) -> np.ndarray:
    cols, rows = np.meshgrid(np.arange(grid.cols), np.arange(grid.rows))
    x = grid.origin_x_m + (cols + 0.5) * grid.resolution_m
    y = grid.origin_y_m + (rows + 0.5) * grid.resolution_m
    return shapely.contains_xy(geometry, x, y)


def _full_mask(geometry, grid: Grid) -> np.ndarray:
    mask = np.zeros((grid.rows, grid.cols), dtype=bool)
    filled = polygon_cells(geometry, grid)
    if filled is not None:
        row0, col0, window = filled
        mask[row0 : row0 + window.shape[0], col0 : col0 + window.shape[1]] = window
    return mask


def _boundary_cells(geometry, grid: Grid, tolerance_m: float) -> np.ndarray:
    cols, rows = np.meshgrid(np.arange(grid.cols), np.arange(grid.rows))
    x = grid.origin_x_m + (cols + 0.5) * grid.resolution_m
    y = grid.origin_y_m + (rows + 0.5) * grid.resolution_m
    return shapely.distance(geometry.boundary, shapely.points(x, y)) <= tolerance_m


point = st.tuples(st.floats(-20, 20), st.floats(-20, 20))


@pytest.mark.slow
@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.lists(point, min_size=3, max_size=12), st.floats(0.2, 2.0))
def test_fill_matches_shapely_on_random_polygons(points, resolution_m):
    polygon = shapely.make_valid(Polygon(points))
    polygon = shapely.union_all(
        [
            g
            for g in getattr(polygon, "geoms", [polygon])
            if g.geom_type in ("Polygon", "MultiPolygon")
        ]
    )
    if polygon.is_empty or polygon.area < 1e-6:
        return
    grid = Grid.covering((-25, -25, 25, 25), resolution_m)
    expected = _mask_by_shapely(polygon, grid)
    got = _full_mask(polygon, grid)
    # A centre exactly on an edge may go either way; everything else must agree.
    with np.errstate(divide="ignore", invalid="ignore"):  # GEOS on degenerate rings
        undecided = _boundary_cells(polygon, grid, 1e-9)
    assert np.array_equal(got[~undecided], expected[~undecided])


def test_fill_handles_holes_and_the_grid_edge():
    outer = Point(0, 0).buffer(10.0)
    ring = outer.difference(Point(0, 0).buffer(4.0))  # a polygon with a hole
    grid = Grid.covering((-6, -12, 12, 12), 0.5)  # cuts the ring at x = -6
    assert np.array_equal(_full_mask(ring, grid), _mask_by_shapely(ring, grid))
    assert not _full_mask(ring, grid)[grid.rows // 2, int((0 - grid.origin_x_m) / 0.5)]


def test_fill_of_a_polygon_off_the_grid_is_empty():
    grid = Grid.covering((0, 0, 10, 10), 1.0)
    assert polygon_cells(Point(100, 100).buffer(3), grid) is None


# --- what the pieces of a net become ------------------------------------------------------


@pytest.mark.parametrize(
    ("permissions", "label"),
    [
        ({"pedestrian"}, Label.SIDEWALK),
        ({"pedestrian", "bicycle"}, Label.SIDEWALK),
        ({"pedestrian", "passenger", "bicycle"}, Label.ROAD),  # shared space: cars come
        ({"passenger", "truck"}, Label.ROAD),
        ({"bicycle"}, Label.ROAD),
        ({"tram"}, Label.ROAD),
    ],
)
def test_lane_labels(permissions, label):
    assert lane_label(permissions) is label


def test_later_labels_win_where_elements_overlap():
    road = MapElement(Label.ROAD, "street:a|b", Point(0, 0).buffer(10))
    crossing = MapElement(Label.CROSSWALK, "crossing:c", LineString([(-10, 0), (10, 0)]).buffer(2))
    grass = MapElement(Label.GRASS, "poly:g", Point(0, 0).buffer(20))
    semantic = rasterise_elements([crossing, road, grass], 0.5, bounds_m=(-25, -25, 25, 25))
    assert semantic.label_at(0.1, 0.1) == Label.CROSSWALK
    assert semantic.label_at(0.1, 5.1) == Label.ROAD
    assert semantic.label_at(0.1, 15.1) == Label.GRASS
    assert semantic.label_at(24.0, 24.0) == Label.UNKNOWN
    names = semantic.metadata["segment_ids"]
    assert names[semantic.segments[semantic.cell_of(0.1, 0.1)]] == "crossing:c"
    assert names[semantic.segments[semantic.cell_of(0.1, 15.1)]] == "poly:g"


def test_a_footway_on_a_road_lane_keeps_only_the_ground_off_the_road():
    car_lane = LineString([(-20, 0), (20, 0)]).buffer(1.6, cap_style="flat")
    beside = LineString([(-20, 1.0), (20, 1.0)]).buffer(1.0, cap_style="flat")  # half on it
    across = LineString([(5, -10), (5, 10)]).buffer(1.0, cap_style="flat")  # no crossing
    on_top = LineString([(-10, 0.2), (0, 0.2)]).buffer(0.5, cap_style="flat")
    far = LineString([(-20, 8), (20, 8)]).buffer(1.0, cap_style="flat")
    walking_area = MapElement(Label.SIDEWALK, "walkingarea:w", Point(-15, 0).buffer(2))
    road = MapElement(Label.ROAD, "street:a|b", car_lane)
    footways = [
        MapElement(Label.SIDEWALK, f"street:{k}", g)
        for k, g in [("beside", beside), ("across", across), ("on_top", on_top), ("far", far)]
    ]
    elements = roads_over_footways([road, walking_area, *footways], [car_lane])
    keys = [e.segment_key for e in elements]
    assert "street:on_top" not in keys  # entirely on the road: no sidewalk left
    kept = {e.segment_key: e.geometry for e in elements}
    assert kept["street:far"].equals(far)
    assert kept["walkingarea:w"].equals(walking_area.geometry)  # walking areas untouched
    assert kept["street:beside"].area == pytest.approx(
        beside.area - beside.intersection(car_lane).area
    )
    assert kept["street:beside"].intersection(car_lane).area < 1e-9
    semantic = rasterise_elements(elements, 0.25, bounds_m=(-25, -12, 25, 12))
    assert semantic.label_at(0.1, 1.45) == Label.ROAD  # the footway's half on the lane
    assert semantic.label_at(0.1, 1.85) == Label.SIDEWALK  # and its half off it
    assert semantic.label_at(5.1, 0.1) == Label.ROAD  # a footway across: the road goes on
    assert semantic.label_at(5.1, 5.1) == Label.SIDEWALK
    assert semantic.label_at(-5.1, 0.1) == Label.ROAD
    assert semantic.label_at(-15.1, 0.1) == Label.SIDEWALK  # a walking area wins as before


def test_nothing_to_rasterise_is_an_error():
    with pytest.raises(MapError, match="nothing to rasterise"):
        rasterise_elements([], 0.5)


# --- agreement with exact geometry on every shipped map -----------------------------------


def _exact_labels(elements, x, y, tolerance_m):
    """Labels of points by shapely, with the paint order; and whether a boundary is near."""
    geometries = np.array([e.geometry for e in elements], dtype=object)
    rank = np.array([PAINT_ORDER.index(e.label) for e in elements])
    values = np.array([int(e.label) for e in elements])
    points = shapely.points(x, y)
    tree = shapely.STRtree(geometries)
    point_index, geometry_index = tree.query(points, predicate="intersects")
    best_rank = np.full(len(points), -1)
    np.maximum.at(best_rank, point_index, rank[geometry_index])
    labels = np.full(len(points), int(Label.UNKNOWN))
    has = best_rank >= 0
    rank_to_value = {r: values[rank == r][0] for r in np.unique(rank)}
    labels[has] = [rank_to_value[r] for r in best_rank[has]]
    boundaries = shapely.STRtree(shapely.boundary(geometries))
    near_index, _ = boundaries.query(points, predicate="dwithin", distance=tolerance_m)
    near = np.zeros(len(points), dtype=bool)
    near[near_index] = True
    return labels, near


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_NETS)
def test_labels_agree_with_exact_geometry(name):
    net_files = shipped_net_files(name)
    resolution_m = 0.5
    elements = load_elements(net_files)
    semantic = rasterise_net(net_files, resolution_m)
    rng = np.random.default_rng(20261212)
    xmin, ymin, xmax, ymax = semantic.bounds_m
    n = 5000
    x = rng.uniform(xmin, xmax, n)
    y = rng.uniform(ymin, ymax, n)
    exact, near_boundary = _exact_labels(elements, x, y, resolution_m / 2)
    raster = semantic.label_at(x, y)
    away = ~near_boundary
    agreement = np.mean(raster[away] == exact[away])
    assert away.sum() > n * 0.5, "most sample points should lie away from boundaries"
    assert agreement >= 0.99, f"{name}: {agreement:.4f} of {away.sum()} points agree"
    # Not an empty agreement: the map has the pedestrian classes the town should have.
    sampled = set(exact[away].tolist())
    assert {int(Label.SIDEWALK), int(Label.ROAD)} <= sampled


def _lane_area(lane):
    width_m = lane.getWidth()
    return LineString([p[:2] for p in lane.getShape()]).buffer(width_m / 2, cap_style="flat")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["village", "downtown", "heidelberg"])
def test_footway_ground_on_a_motor_lane_is_road(name):
    """Points well inside both a pedestrian-only lane and a lane cars use read road."""
    net_files = shipped_net_files(name)
    semantic = cached_semantic_map(net_files, 0.5, cache_dir=None)
    net = read_net(net_files.net_path)
    footways, vehicle_lanes = [], []
    for edge in net.getEdges(withInternal=False):
        for lane in edge.getLanes():
            if lane.getPermissions() & ROAD_VEHICLE_CLASSES:
                vehicle_lanes.append(_lane_area(lane))
            elif lane.getPermissions() == {"pedestrian"}:
                footways.append(_lane_area(lane))
    tree = shapely.STRtree(vehicle_lanes)
    walk_index, lane_index = tree.query(footways, predicate="intersects")
    shared = shapely.intersection(
        np.array(footways)[walk_index], np.array(vehicle_lanes)[lane_index]
    )
    inside = shapely.buffer(shared[shapely.area(shared) > 2.0], -0.5)
    inside = inside[~shapely.is_empty(inside)]
    assert len(inside) >= 3, f"{name} has footways mapped over its streets"
    points = [g.representative_point() for g in inside]
    x, y = shapely.get_x(points), shapely.get_y(points)
    labels = semantic.label_at(x, y)
    names = np.array(semantic.metadata["segment_ids"])[semantic.segments[semantic.cell_of(x, y)]]
    # a crossing or walking area painted there still wins; a footway lane never
    on_footway = (labels == Label.SIDEWALK) & ~np.char.startswith(names, "walkingarea:")
    assert not np.any(on_footway), names[on_footway]
    assert np.mean(labels == Label.ROAD) >= 0.9


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED_NETS)
def test_net_pieces_land_on_their_labels(name):
    """Midpoints of crossings and sidewalk lanes, read from sumolib directly, carry their label."""
    net_files = shipped_net_files(name)
    semantic = cached_semantic_map(net_files, 0.5, cache_dir=None)
    net = read_net(net_files.net_path)
    crossings, sidewalks = [], []
    for edge in net.getEdges(withInternal=True):
        for lane in edge.getLanes():
            middle = LineString([p[:2] for p in lane.getShape()]).interpolate(0.5, normalized=True)
            if edge.getFunction() == "crossing":
                crossings.append((middle.x, middle.y))
            elif edge.getFunction() == "" and lane.getPermissions() == {"pedestrian"}:
                sidewalks.append((middle.x, middle.y))
    assert crossings and sidewalks, f"{name} should have crossings and sidewalks"
    on_crosswalk = semantic.label_at(*np.array(crossings).T) == Label.CROSSWALK
    on_sidewalk = np.isin(
        semantic.label_at(*np.array(sidewalks).T), [Label.SIDEWALK, Label.CROSSWALK]
    )
    assert on_crosswalk.mean() >= 0.95
    assert on_sidewalk.mean() >= 0.95


def test_grid_has_every_label_and_local_segments():
    semantic = cached_semantic_map(shipped_net_files("grid"), 0.5)
    present = {Label(v) for v in np.unique(semantic.labels)}
    assert present >= {Label.SIDEWALK, Label.CROSSWALK, Label.ROAD, Label.GRASS, Label.UNKNOWN}
    road_segments = np.unique(semantic.segments[semantic.labels == Label.ROAD])
    assert len(road_segments) > 10, "roads must come in many pieces (streets and junctions)"


# --- caching ------------------------------------------------------------------------------


def test_cache_is_used_while_the_net_is_unchanged(tmp_path):
    net_files = shipped_net_files("grid")
    first = cached_semantic_map(net_files, 1.0, cache_dir=tmp_path)
    cache_file = tmp_path / f"grid-{source_digest(net_files)}.semantic-1m.npz"
    assert [p.name for p in tmp_path.iterdir()] == [cache_file.name]
    stamp = cache_file.stat().st_mtime_ns
    second = cached_semantic_map(net_files, 1.0, cache_dir=tmp_path)
    assert cache_file.stat().st_mtime_ns == stamp
    assert np.array_equal(first.labels, second.labels)
    assert np.array_equal(first.segments, second.segments)


def test_a_stale_or_broken_cache_is_rebuilt(tmp_path):
    net_files = shipped_net_files("grid")
    cache_file = tmp_path / f"grid-{source_digest(net_files)}.semantic-1m.npz"
    cache_file.write_bytes(b"not a map")
    semantic = cached_semantic_map(net_files, 1.0, cache_dir=tmp_path)
    assert SemanticMap.load(cache_file).shape == semantic.shape


def test_unknown_net_name_is_a_clear_error(tmp_path):
    with pytest.raises(Exception, match="no net 'atlantis'") as info:
        resolve_net("atlantis", nets_dir=tmp_path)
    assert "RcrError" in [c.__name__ for c in type(info.value).__mro__]


def test_map_command_draws_a_picture_with_the_data_credit(tmp_path, capsys):
    from rcr_sumo.cli import main
    from rcr_sumo.maps.nets import read_credit

    assert (
        read_credit(shipped_net_files("downtown").folder) == "© OpenStreetMap contributors (ODbL)"
    )
    assert "CARLA" in read_credit(shipped_net_files("town10hd").folder)
    out = tmp_path / "grid.png"
    saved = tmp_path / "grid.npz"
    code = main(
        [
            "map",
            str(shipped_net_files("grid").folder),
            "-o",
            str(out),
            "--resolution",
            "1",
            "--save-map",
            str(saved),
            "--no-cache",
        ]
    )
    assert code == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert SemanticMap.load(saved).resolution_m == 1.0
    assert "wrote" in capsys.readouterr().out


def test_map_command_errors_are_one_line(tmp_path, capsys):
    from rcr_sumo.cli import main

    assert main(["map", "atlantis"]) == 2
    assert main(["map", str(shipped_net_files("grid").folder), "-o", str(tmp_path / "x.txt")]) == 2
    assert main(["map", str(shipped_net_files("grid").folder), "--resolution", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("rcr-sumo map: error:") for line in err)
