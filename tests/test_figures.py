"""The fixed panel layout of :func:`humoc.figures.panel_grid`: every panel, title and tick
label lies on the page and no two panels overlap, so figures laid out with it can be saved
uncropped (one draw per format)."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from humoc.figures import panel_grid, save_figure


def _drawn_grid(panels=34, columns=6):
    figure = Figure(figsize=(3.0 * columns, 1.8 * -(-panels // columns) + 0.6))
    axes = panel_grid(figure, panels, columns, title="joint angles [deg] vs time [s]")
    t = np.linspace(2.6, 3.7, 60)
    for i, ax in enumerate(axes):
        ax.plot(t, 40.0 * np.sin(3 * t + i) - 20.0 * i)
        ax.set_title(f"dof_{i}_rotY", fontsize=8)
        ax.tick_params(labelsize=6)
    canvas = FigureCanvasAgg(figure)
    canvas.draw()
    return figure, axes, canvas.get_renderer()


def test_panels_titles_and_tick_labels_lie_on_the_page_without_overlap():
    figure, axes, renderer = _drawn_grid()
    assert len(axes) == 34 and len(figure.axes) == 34
    page = figure.bbox
    # each panel as drawn (axes, its title and tick labels) and the figure title
    boxes = [ax.get_tightbbox(renderer) for ax in axes]
    for box in boxes + [figure._suptitle.get_window_extent(renderer)]:
        assert box.x0 >= page.x0 - 0.5 and box.x1 <= page.x1 + 0.5, box
        assert box.y0 >= page.y0 - 0.5 and box.y1 <= page.y1 + 0.5, box
    # and they do not overlap one another
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            overlap_x = min(a.x1, b.x1) - max(a.x0, b.x0)
            overlap_y = min(a.y1, b.y1) - max(a.y0, b.y0)
            assert overlap_x <= 0 or overlap_y <= 0
    # the figure title sits above every panel title
    top_of_panels = max(ax.title.get_window_extent(renderer).y1 for ax in axes)
    assert figure._suptitle.get_window_extent(renderer).y0 > top_of_panels


def test_time_tick_labels_only_on_the_lowest_panel_of_each_column():
    _, axes, _ = _drawn_grid(panels=34, columns=6)
    labelled = [i for i, ax in enumerate(axes) if any(t.get_text() for t in ax.get_xticklabels())]
    # 34 panels on 6 columns: the last row holds panels 30-33, the row above 28 and 29
    assert labelled == [28, 29, 30, 31, 32, 33]
    shared = axes[0].get_shared_x_axes()
    assert all(shared.joined(axes[0], ax) for ax in axes)


def test_a_grid_that_does_not_fit_its_figure_is_refused():
    with pytest.raises(ValueError, match="no room"):
        panel_grid(Figure(figsize=(2.0, 2.0)), 12, 6)


def test_uncropped_figures_keep_the_page_size(tmp_path):
    figure, _, _ = _drawn_grid(panels=6, columns=3)
    png, svg = save_figure(figure, tmp_path, "grid", dpi=50, crop=False)
    from PIL import Image

    width, height = figure.get_size_inches()
    assert Image.open(png).size == (round(50 * width), round(50 * height))
    assert svg.read_text(encoding="utf-8").lstrip().startswith("<?xml")


def _matplotlib_png(figure, dpi, crop):
    import io

    buffer = io.BytesIO()
    FigureCanvasAgg(figure)
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight" if crop else None)
    return buffer.getvalue()


def _tight_layout_figure(outside_legend=False):
    figure = Figure(figsize=(6.0, 3.5))
    left, right = figure.subplots(1, 2)
    t = np.linspace(0.0, 1.5, 80)
    left.plot(t, np.sin(4 * t), label="knee")
    right.plot(t, 30.0 * np.cos(3 * t), label="hip")
    left.set_title("joint angle [rad]")
    right.set_ylabel("torque [N m]")
    figure.suptitle("a cropped figure")
    figure.tight_layout()
    if outside_legend:  # beyond the page's right edge: a crop takes it in
        right.legend(loc="center left", bbox_to_anchor=(1.05, 0.5))
    return figure


@pytest.mark.parametrize("outside_legend", [False, True])
@pytest.mark.parametrize("crop", [True, False])
def test_png_matches_matplotlibs_own_crop(outside_legend, crop):
    """The PNG cut from one drawing holds what matplotlib's ``bbox_inches="tight"`` holds:
    its size within the pad (which stops at the page edge here), every inked pixel, also
    where the crop reaches beyond the page."""
    import io

    from PIL import Image

    from humoc.figures import CROP_PAD_IN, png_bytes

    dpi = 100
    ours = Image.open(io.BytesIO(png_bytes(_tight_layout_figure(outside_legend), dpi, crop)))
    theirs = Image.open(
        io.BytesIO(_matplotlib_png(_tight_layout_figure(outside_legend), dpi, crop))
    )
    pad_px = 2 * CROP_PAD_IN * dpi + 1
    for mine, reference in zip(ours.size, theirs.size, strict=True):
        assert reference - pad_px <= mine <= reference + 1
    if crop and outside_legend:
        assert ours.size[0] > 600  # wider than the 6 in page: the legend is in
    if not crop:
        assert ours.size == (600, 350)

    def ink(image):
        return int((np.asarray(image.convert("L")) < 128).sum())

    assert ink(theirs) > 2000
    assert abs(ink(ours) - ink(theirs)) <= 0.01 * ink(theirs)
