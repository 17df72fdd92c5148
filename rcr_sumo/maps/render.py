"""Pictures of semantic maps: labels with a legend, a scale bar and the data's credit.

Later stages draw on top of :func:`draw_semantic_map` (trajectories, relaxed regions).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rcr_sumo.errors import InputError
from rcr_sumo.files import atomic_write
from rcr_sumo.maps.semantic_map import Label, SemanticMap

LABEL_COLOURS = {
    Label.UNKNOWN: "#f4f4f2",
    Label.SIDEWALK: "#b8b2a7",
    Label.CROSSWALK: "#f2d43d",
    Label.ROAD: "#4a4a55",
    Label.GRASS: "#7fbf5f",
    Label.BUILDING: "#c9785d",
}
LABEL_NAMES = {
    Label.UNKNOWN: "off map / unknown",
    Label.SIDEWALK: "sidewalk",
    Label.CROSSWALK: "crosswalk",
    Label.ROAD: "road",
    Label.GRASS: "grass",
    Label.BUILDING: "building",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; never open a window
    import matplotlib.pyplot as plt

    return plt


def nice_scale_length_m(width_m: float) -> float:
    """A round length (1, 2, 5 x 10^k m) of about a fifth of the map's width."""
    target = max(width_m / 5.0, 1e-6)
    power = 10.0 ** np.floor(np.log10(target))
    for step in (5.0, 2.0, 1.0):
        if step * power <= target:
            return step * power
    return power


# A whole-map picture is about 1000 pixels across: more cells than this per side are never
# seen, and matplotlib holds about 70 bytes per cell drawn (a 4000 x 4000 grid: 1.1 GB).
MAX_DRAWN_CELLS = 1200


def drawn_stride(shape: tuple[int, int], max_cells: int | None) -> int:
    """Every how many cells one is drawn so that at most ``max_cells`` are drawn per side."""
    if max_cells is None:
        return 1
    return max(1, -(-max(shape) // max_cells))  # ceiling division


def label_counts(labels: np.ndarray, rows_per_chunk: int = 1024) -> np.ndarray:
    """Cells per label value, counted a band of rows at a time.

    ``np.bincount`` (and ``np.unique``) first copy the whole grid as 8-byte integers: 2.5 GB
    for a town of 300 million cells. Band by band the copy stays small.
    """
    counts = np.zeros(len(Label), dtype=np.int64)
    for row in range(0, labels.shape[0], rows_per_chunk):
        band = labels[row : row + rows_per_chunk].ravel()
        counts += np.bincount(band, minlength=len(Label))[: len(Label)]
    return counts


def draw_semantic_map(
    ax,
    semantic: SemanticMap,
    *,
    legend: bool = True,
    scale_bar: bool = True,
    max_cells: int | None = None,
):
    """Draw the labels on ``ax`` in SUMO's x/y metres (north up).

    ``max_cells`` draws every k-th cell of every k-th row (nearest-neighbour, as matplotlib
    shows a grid larger than the picture) so that at most that many are drawn per side; the
    default draws every cell, for pictures that zoom in.
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap

    colours = ListedColormap([LABEL_COLOURS[label] for label in Label])
    norm = BoundaryNorm(np.arange(len(Label) + 1) - 0.5, len(Label))
    stride = drawn_stride(semantic.shape, max_cells)
    drawn = semantic.labels[::stride, ::stride]  # a view: no copy of a big grid
    xmin, ymin, _, _ = semantic.bounds_m
    # Each drawn cell stands for a stride x stride block; the last block may overhang.
    xmax = xmin + drawn.shape[1] * stride * semantic.resolution_m
    ymax = ymin + drawn.shape[0] * stride * semantic.resolution_m
    ax.imshow(
        drawn,
        origin="lower",
        extent=(xmin, xmax, ymin, ymax),
        cmap=colours,
        norm=norm,
        interpolation="nearest",
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    if legend:
        handles = label_legend_handles(np.flatnonzero(label_counts(semantic.labels)))
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if scale_bar:
        draw_scale_bar(ax, semantic.resolution_m)


def label_legend_handles(label_values) -> list:
    """Legend patches (colour and name) for these label values, in Label order."""
    from matplotlib.patches import Patch

    return [
        Patch(facecolor=LABEL_COLOURS[Label(v)], edgecolor="#333333", label=LABEL_NAMES[Label(v)])
        for v in sorted({int(v) for v in label_values})
    ]


def draw_credit(fig, credit: str | None) -> None:
    """The map data's credit line in the figure's lower left corner (the licence asks for it)."""
    if credit:
        fig.text(0.01, 0.01, credit, fontsize=7, color="#555555")


def draw_scale_bar(ax, min_thickness_m: float = 0.5) -> None:
    """A scale bar of a round length, about a fifth of the axes' current width.

    Call it after the view is set (a zoomed picture needs a shorter bar).
    """
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    x_low, x_high = ax.get_xlim()
    width_m = abs(x_high - x_low)
    length_m = nice_scale_length_m(width_m)
    label = f"{length_m / 1000:g} km" if length_m >= 1000 else f"{length_m:g} m"
    bar = AnchoredSizeBar(
        ax.transData,
        length_m,
        label,
        loc="lower right",
        pad=0.6,
        sep=4,
        frameon=True,
        size_vertical=max(width_m / 300.0, min_thickness_m),
    )
    bar.patch.set_alpha(0.8)
    ax.add_artist(bar)


def render_semantic_map(
    semantic: SemanticMap,
    output: str | Path,
    *,
    title: str | None = None,
    credit: str | None = None,
    dpi: int = 150,
) -> Path:
    """Write a PNG (or any format matplotlib knows by the suffix) of the semantic map."""
    output = Path(output)
    if output.suffix.lower() not in {".png", ".pdf", ".svg", ".jpg", ".jpeg"}:
        raise InputError(f"cannot write a picture to {output}: use a .png, .pdf, .svg or .jpg name")
    plt = _pyplot()
    width_m, height_m = semantic.size_m
    aspect = height_m / width_m if width_m > 0 else 1.0
    fig_width_in = 9.0
    fig, ax = plt.subplots(figsize=(fig_width_in, min(max(fig_width_in * aspect * 0.78, 3.5), 14)))
    try:
        draw_semantic_map(ax, semantic, max_cells=MAX_DRAWN_CELLS)
        ax.set_title(
            title
            or f"{semantic.metadata.get('net', 'semantic map')} ({semantic.resolution_m:g} m cells)"
        )
        draw_credit(fig, credit)
        fig.tight_layout()
        output.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(output) as stream:
            fig.savefig(stream, format=output.suffix[1:].lower(), dpi=dpi)
    finally:
        plt.close(fig)
    return output
