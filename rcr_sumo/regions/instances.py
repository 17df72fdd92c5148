"""Instances: the ground-truth map's segment layer refined into connected pieces."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from rcr_sumo.maps.semantic_map import Label, SemanticMap

_N_LABELS = len(Label)


def split_instances(semantic_map: SemanticMap) -> SemanticMap:
    """The map with its segment layer refined into instances: one id per connected piece.

    A SUMO street (one segment id) holds both its sidewalks and its carriageway; as regions
    they should be separate instances (this sidewalk, that sidewalk), as an instance-
    segmenting sensor would report them. Instances are the 4-connected components of equal
    (label, segment) over the whole ground-truth map, numbered in the order of
    (segment, label, first cell): a function of the map alone. Cells of buildings and
    UNKNOWN keep -1. Without a segment layer, every connected blob of a label is an instance.
    ``metadata["instance_segments"]`` maps each instance to its original segment.
    """
    labels = semantic_map.labels
    segments = (
        semantic_map.segments
        if semantic_map.segments is not None
        else np.full(labels.shape, -1, np.int32)
    )
    walkable = (labels != Label.BUILDING) & (labels != Label.UNKNOWN)
    key = np.where(walkable, (segments.astype(np.int64) + 1) * _N_LABELS + labels, -1)
    component = _global_components(key)
    flat_comp = component.ravel()
    flat_key = key.ravel()
    cells = np.flatnonzero(flat_comp >= 0)
    comp = flat_comp[cells]
    n = int(comp.max()) + 1 if comp.size else 0
    first_cell = np.full(n, np.iinfo(np.int64).max)
    np.minimum.at(first_cell, comp, cells)
    comp_key = flat_key[first_cell] if n else np.zeros(0, np.int64)
    comp_segment = comp_key // _N_LABELS - 1
    comp_label = comp_key % _N_LABELS
    order = np.lexsort((first_cell, comp_label, comp_segment))
    instance_of_comp = np.empty(n, np.int64)
    instance_of_comp[order] = np.arange(n)
    instances = np.full(labels.size, -1, np.int32)
    instances[cells] = instance_of_comp[comp]
    metadata = dict(semantic_map.metadata)
    metadata["instance_segments"] = comp_segment[order].tolist()
    return SemanticMap(
        labels,
        semantic_map.resolution_m,
        semantic_map.origin_xy_m,
        metadata,
        instances.reshape(labels.shape),
    )


def _global_components(key: np.ndarray) -> np.ndarray:
    """4-connected components of equal key >= 0 over a whole grid (-1 elsewhere).

    Only cells with a key are graph nodes (on a town, UNKNOWN and buildings are most of
    the grid), so the C-backed connected-components pass stays small.
    """
    rows, cols = key.shape
    flat = key.ravel()
    node_of_cell = np.full(flat.size, -1, np.int64)
    cells = np.flatnonzero(flat >= 0)
    node_of_cell[cells] = np.arange(cells.size)
    grid = node_of_cell.reshape(rows, cols)
    sources, targets = [], []
    for a, b in ((grid[:, :-1], grid[:, 1:]), (grid[:-1, :], grid[1:, :])):
        a, b = a.ravel(), b.ravel()
        both = (a >= 0) & (b >= 0)
        a, b = a[both], b[both]
        same = flat[cells[a]] == flat[cells[b]]
        sources.append(a[same])
        targets.append(b[same])
    a, b = np.concatenate(sources), np.concatenate(targets)
    graph = coo_matrix((np.ones(a.size, np.int8), (a, b)), shape=(cells.size, cells.size)).tocsr()
    _, component = connected_components(graph, directed=False)
    out = np.full(flat.size, -1, np.int64)
    out[cells] = component
    return out.reshape(rows, cols)
