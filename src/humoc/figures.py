"""Writing matplotlib figures: the one place every layer saves its figures from.

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, so no
GUI backend and no global pyplot state are involved.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

SUFFIXES = ("png", "svg")


def save_figure(figure: Figure, folder: Path, stem: str, dpi: int = 120) -> list[Path]:
    """Write ``folder/stem.png`` and ``folder/stem.svg``; returns their paths."""
    FigureCanvasAgg(figure)
    paths = []
    for suffix in SUFFIXES:
        path = Path(folder) / f"{stem}.{suffix}"
        figure.savefig(path, dpi=dpi, bbox_inches="tight")
        paths.append(path)
    return paths
