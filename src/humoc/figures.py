"""Writing matplotlib figures: the one place every layer saves its figures from.

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, so no
GUI backend and no global pyplot state are involved.

Drawing dominates the cost of a many-panel figure (about 1 s for 34 panels on one core), so
a figure laid out by :func:`panel_grid` is saved with ``crop=False``: one draw per format,
where ``tight_layout`` and a cropped bounding box draw it three times.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

SUFFIXES = ("png", "svg")


def save_figure(
    figure: Figure, folder: Path, stem: str, dpi: int = 120, crop: bool = True
) -> list[Path]:
    """Write ``folder/stem.png`` and ``folder/stem.svg``; returns their paths.

    ``crop``: trim the page to the drawn content (an extra draw per format); leave it off for
    figures whose margins are fixed (:func:`panel_grid`).
    """
    FigureCanvasAgg(figure)
    paths = []
    for suffix in SUFFIXES:
        path = Path(folder) / f"{stem}.{suffix}"
        figure.savefig(path, dpi=dpi, bbox_inches="tight" if crop else None)
        paths.append(path)
    return paths


def panel_grid(
    figure: Figure,
    panels: int,
    columns: int,
    *,
    title: str | None = None,
    margins_in: tuple[float, float, float, float] = (0.5, 0.25, 0.35, 0.65),
    gaps_in: tuple[float, float] = (0.45, 0.4),
    y_ticks: int = 4,
) -> list[Axes]:
    """``panels`` axes on a grid of ``columns`` columns sharing the time (x) axis, laid out
    with fixed margins instead of ``tight_layout``.

    ``title``: the figure's title, placed 0.1 in below the top edge; ``margins_in``: left,
    right, bottom and top margins in inches (the top one holds the title and the first
    row's panel titles); ``gaps_in``: horizontal and vertical gaps between panels in inches
    (room for the y tick labels and each panel's title). x tick labels appear on the lowest
    panel of each column only; ``y_ticks`` caps the y ticks per panel. Returns the axes in
    row-major order; grid cells beyond ``panels`` are removed.
    """
    rows = -(-panels // columns)
    width, height = figure.get_size_inches()
    left, right, bottom, top = margins_in
    gap_x, gap_y = gaps_in
    panel_w = (width - left - right - (columns - 1) * gap_x) / columns
    panel_h = (height - bottom - top - (rows - 1) * gap_y) / rows
    if panel_w <= 0 or panel_h <= 0:
        raise ValueError(
            f"a {width} x {height} in figure has no room for {rows} x {columns} panels"
        )
    grid = figure.subplots(rows, columns, sharex=True, squeeze=False)
    figure.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        bottom=bottom / height,
        top=1.0 - top / height,
        wspace=gap_x / panel_w,
        hspace=gap_y / panel_h,
    )
    if title is not None:
        figure.suptitle(title, y=1.0 - 0.1 / height, va="top")
    cells = list(np.ravel(grid))
    for axes in cells[panels:]:
        figure.delaxes(axes)
    used = cells[:panels]
    for index, axes in enumerate(used):
        lowest = index + columns >= panels
        axes.tick_params(labelbottom=lowest)
        axes.locator_params(axis="y", nbins=y_ticks)
    return used
