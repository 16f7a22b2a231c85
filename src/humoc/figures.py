"""Writing matplotlib figures: the one place every layer saves its figures from.

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, so no
GUI backend and no global pyplot state are involved.

Drawing dominates the cost of a many-panel figure (about 1 s for 34 panels on one core), so
:func:`save_figure` draws a figure once per format (the PNG cut from one Agg drawing, whose
renderer also gives the crop box) where matplotlib's ``bbox_inches="tight"`` draws it twice
per format, and a figure laid out by :func:`panel_grid` (no ``tight_layout``, which draws
too) is saved with ``crop=False``.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.transforms import Bbox
from PIL import Image

#: Margin [in] around the drawn content of a cropped figure (matplotlib's ``pad_inches``).
CROP_PAD_IN = 0.1


def save_figure(
    figure: Figure, folder: Path, stem: str, dpi: int = 120, crop: bool = True
) -> list[Path]:
    """Write ``folder/stem.png`` and ``folder/stem.svg``; returns their paths.

    ``crop``: trim the page to the drawn content plus :data:`CROP_PAD_IN` (as matplotlib's
    ``bbox_inches="tight"``). The figure is drawn once for the PNG, which is cut from that
    drawing, and once for the SVG.
    """
    folder = Path(folder)
    png, box = _png(figure, dpi, crop)
    png_path = folder / f"{stem}.png"
    png_path.write_bytes(png)
    svg_path = folder / f"{stem}.svg"
    figure.savefig(svg_path, dpi=dpi, bbox_inches=box)
    return [png_path, svg_path]


def png_bytes(figure: Figure, dpi: int = 120, crop: bool = True) -> bytes:
    """The figure as PNG file contents (``crop`` as in :func:`save_figure`)."""
    return _png(figure, dpi, crop)[0]


def _png(figure: Figure, dpi: int, crop: bool) -> tuple[bytes, Bbox | None]:
    """One Agg drawing of ``figure`` at ``dpi``: the PNG bytes and the crop box [in] (None
    uncropped). Content beyond the page edge, which a crop takes in, is drawn again on a
    larger page by matplotlib instead of cut from the drawing; content on the page keeps as
    much of its pad as the page holds."""
    figure.set_dpi(dpi)
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    if not crop:
        return _encoded(np.asarray(canvas.buffer_rgba()), dpi), None
    content = figure.get_tightbbox(canvas.get_renderer())
    box = content.padded(CROP_PAD_IN)
    width, height = figure.get_size_inches()
    if not (content.x0 >= 0 and content.y0 >= 0 and content.x1 <= width and content.y1 <= height):
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=dpi, bbox_inches=box)
        return buffer.getvalue(), box
    # the content is on the page: cut it from the drawing, with as much of the pad as the
    # page holds
    box = Bbox.intersection(box, Bbox.from_bounds(0.0, 0.0, width, height))
    pixels = np.asarray(canvas.buffer_rgba())
    rows = pixels.shape[0]
    left, right = int(np.floor(box.x0 * dpi)), int(np.ceil(box.x1 * dpi))
    top, bottom = rows - int(np.ceil(box.y1 * dpi)), rows - int(np.floor(box.y0 * dpi))
    return _encoded(pixels[max(top, 0) : bottom, max(left, 0) : right], dpi), box


def _encoded(pixels: np.ndarray, dpi: int) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(pixels), "RGBA").save(buffer, format="png", dpi=(dpi, dpi))
    return buffer.getvalue()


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
