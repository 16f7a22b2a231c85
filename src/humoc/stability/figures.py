"""Figures of a gait analysis in the layout of thesis Figs. 5.15-5.17 (matplotlib, Agg).

Figures are drawn on :class:`matplotlib.figure.Figure` objects with the Agg canvas, so no GUI
backend and no global pyplot state are involved. Colours follow the thesis: left green, right
red.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from humoc.figures import save_figure
from humoc.mocap import EventKind, Side
from humoc.stability.analysis import GaitAnalysis

COLOURS = {Side.LEFT: "tab:green", Side.RIGHT: "tab:red"}


def footprints_figure(analysis: GaitAnalysis) -> Figure:
    """Fig. 5.15: footprints, ICaP (solid) and gCOM (dashed) paths, ICaP before (triangle) and
    after (circle) each heel strike, gCOM at heel strike (+); x forward, y left [m]."""
    figure = Figure(figsize=(10, 3.8))
    axes = figure.add_subplot()
    for side, _, outline in analysis.footprints_m:
        if np.isfinite(outline).all() and len(outline) >= 3:
            axes.add_patch(
                Polygon(outline[:, :2], closed=True, alpha=0.25, color=COLOURS[side], lw=1)
            )
    if analysis.capture_point_m is not None:
        axes.plot(*analysis.capture_point_m[:, :2].T, "k-", lw=1.2, label="ICaP")
        axes.plot(*analysis.gcom_m[:, :2].T, "k--", lw=1.0, label="gCOM")
    for k, hs in enumerate(analysis.heel_strikes):
        colour = COLOURS[hs.side]
        labels = ("ICaP before HS", "ICaP after HS", "gCOM at HS") if k == 0 else ("",) * 3
        axes.plot(*hs.capture_point_before_m[:2], "^", color=colour, mfc="none", label=labels[0])
        axes.plot(*hs.capture_point_after_m[:2], "o", color=colour, mfc="none", label=labels[1])
        axes.plot(*hs.gcom_m[:2], "+", color=colour, ms=9, label=labels[2])
    for side in (Side.LEFT, Side.RIGHT):
        axes.plot([], [], "s", color=COLOURS[side], alpha=0.4, label=f"{side} foot")
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel("x (walking direction) [m]")
    axes.set_ylabel("y (left) [m]")
    axes.set_title("Footprints, instantaneous capture point and ground COM (cf. Fig. 5.15)")
    if axes.get_legend_handles_labels()[0]:
        axes.legend(loc="upper left", fontsize=7, ncol=4)
    axes.autoscale_view()
    return figure


def orbital_energy_figure(analysis: GaitAnalysis) -> Figure:
    """Fig. 5.17: sagittal E_inst,x per support phase, with E_res,inst before (triangle) and
    after (circle) each heel strike [m^2/s^2]."""
    figure = Figure(figsize=(8, 3.8))
    axes = figure.add_subplot()
    if analysis.orbital_energy is not None:
        t = analysis.time_s
        for side, label in (
            (Side.RIGHT, "Left swing/right support"),
            (Side.LEFT, "Right swing/left support"),
        ):
            values = np.where(
                analysis.supporting_side == str(side), analysis.orbital_energy[:, 0], np.nan
            )
            axes.plot(t, values, color=COLOURS[side], label=label)
        for hs in analysis.heel_strikes:
            colour = COLOURS[hs.side]
            axes.plot(hs.heel_strike_s, hs.energy_before[0], "^", color=colour, mfc="none")
            axes.plot(hs.post_impact_s, hs.energy_after[0], "o", color=colour, mfc="none")
    axes.axhline(0.0, color="0.6", lw=0.8)
    axes.set_xlabel("time [s]")
    axes.set_ylabel("E_inst,x [m^2/s^2]")
    axes.set_title("Instantaneous orbital energy per support phase (cf. Fig. 5.17)")
    if axes.get_legend_handles_labels()[0]:
        axes.legend(fontsize=8)
    return figure


def com_velocity_figure(analysis: GaitAnalysis, events) -> Figure:
    """Fig. 5.16: forward COM velocity with heel strikes (solid) and toe offs (dashed)."""
    figure = Figure(figsize=(8, 3.5))
    axes = figure.add_subplot()
    if analysis.com_velocity_m_s is not None:
        axes.plot(analysis.time_s, analysis.com_velocity_m_s[:, 0], "k-", lw=1.2)
    for event in events:
        style = "-" if event.kind is EventKind.HEEL_STRIKE else "--"
        axes.axvline(event.time_s, color=COLOURS[event.side], ls=style, lw=0.8)
    axes.set_xlabel("time [s]")
    axes.set_ylabel("v_com,x [m/s]")
    axes.set_title("Step-by-step COM velocity (cf. Fig. 5.16)")
    return figure


def write_figures(analysis: GaitAnalysis, events, folder: Path) -> list[Path]:
    """Write footprints (5.15), com_velocity (5.16) and orbital_energy (5.17) as PNG and SVG.

    Tick labels use an ASCII minus so that the SVG files are plain ASCII.
    """
    with rc_context({"axes.unicode_minus": False, "svg.hashsalt": "humoc"}):
        paths = save_figure(
            footprints_figure(analysis), folder, "footprints_capture_point", dpi=150
        )
        paths += save_figure(com_velocity_figure(analysis, events), folder, "com_velocity", dpi=150)
        paths += save_figure(orbital_energy_figure(analysis), folder, "orbital_energy", dpi=150)
    return paths
