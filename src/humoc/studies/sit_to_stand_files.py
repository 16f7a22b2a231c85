"""Files and figures of sit-to-stand results (thesis Tables 6.2/6.4, Figs. 6.3 and 6.5-6.8).

Per case, in its folder:

* ``motion.csv``: one row per node of both phases (the boundary node appears once per phase):
  ``time_s, phase``, joint angles ``<dof>_deg``, velocities ``<dof>_deg_s``, torques
  ``<dof>_nm``, chair force ``chair_{x,z}_n`` (preparation only, blank in the transfer),
  support forces ``<point>_{x,z}_n`` and support-point positions ``<point>_{x,z}_m`` in the
  ground frame (x forward from the ankle, z up).
* ``sts.mot``: joint angles in degrees as an OpenSim storage (the boundary node once).
* ``solution.json``: the engine's solution file (:mod:`humoc.ocp.solution`).
* figures ``sequence``, ``joint_angles``, ``joint_torques`` (and ``support_forces`` when
  assisted) as PNG and SVG.

Requirements for device design (``requirements.json``, format ``humoc-sts-requirements``
version 1), one per assisted subject (support points ``support_mid_trunk``, ``support_knee``
and ``support_forearm`` for level severely-impaired, the hands' ``wrist`` for
moderately-impaired)::

    {"format": "humoc-sts-requirements", "version": 1,
     "subject": {...}, "level": "severely-impaired" | "moderately-impaired",
     "phases": [{"name", "duration_s", "time_s": [...]}, ...],
     "support_points": {"<point>": {"position_m": [[x, z], ...], "force_n": [[fx, fz], ...]}},
     "joint_angles_rad": {"<dof>": [...]}, "chair": {"seat_x_m", "seat_z_m"}}

Positions are in the ground frame of the sit-to-stand model, forces act on the subject, and
every list has one entry per node of the phases in order (each phase's nodes, boundary
included).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from humoc.errors import InputError
from humoc.figures import panel_grid, save_figure
from humoc.mocap import write_storage
from humoc.studies.sit_to_stand import (
    PREPARATION,
    SitToStandResult,
)

REQUIREMENTS_FORMAT = "humoc-sts-requirements"
REQUIREMENTS_VERSION = 1

_STICK = ("heel", "toe", "ankle", "support_knee", "hip", "support_mid_trunk", "shoulder", "vertex")
_ARM = ("shoulder", "elbow", "wrist")


def write_case(result: SitToStandResult, folder: Path) -> list[Path]:
    """Write the files of one case into ``folder`` (created); returns the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = [_write_motion_csv(result, folder / "motion.csv"), _write_mot(result, folder)]
    paths.append(result.solution.save(folder / "solution.json"))
    paths += save_figure(sequence_figure(result), folder, "sequence")
    paths += save_figure(joint_figure([result], "q"), folder, "joint_angles")
    paths += save_figure(joint_figure([result], "tau"), folder, "joint_torques")
    if result.study.assistance:
        paths += save_figure(support_figure([result]), folder, "support_forces")
        paths.append(write_requirements(result, folder / "requirements.json"))
    return paths


def _write_motion_csv(result: SitToStandResult, path: Path) -> Path:
    names = [n.removesuffix("_rotY") for n in result.dof_names]
    actuated = [result.dof_names[i].removesuffix("_rotY") for i in result.study.functions.actuated]
    q, qdot, tau = (result.stacked(v) for v in ("q", "qdot", "tau"))
    points = result.point_trajectories_m()
    forces = result.support_forces_n()
    chair = result.chair_force_n()
    phases = result.phase_of_node()
    header = ["time_s", "phase"]
    header += [f"{n}_deg" for n in names] + [f"{n}_deg_s" for n in names]
    header += [f"{n}_nm" for n in actuated] + ["chair_x_n", "chair_z_n"]
    header += [f"{p}_{a}_n" for p in forces for a in "xz"]
    header += [f"{p}_{a}_m" for p in points for a in "xz"]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        for k, (t, phase) in enumerate(zip(result.time_s(), phases, strict=True)):
            chair_values = list(chair[:, k]) if phase == PREPARATION else ["", ""]
            row = [f"{t:.6f}", phase]
            row += [f"{v:.6g}" for v in np.degrees(q[:, k])]
            row += [f"{v:.6g}" for v in np.degrees(qdot[:, k])]
            row += [f"{v:.6g}" for v in tau[:, k]]
            row += [v if v == "" else f"{v:.6g}" for v in chair_values]
            row += [f"{v:.6g}" for p in forces for v in forces[p][:, k]]
            row += [f"{v:.6g}" for p in points for v in points[p][:, k]]
            writer.writerow(row)
    return path


def _write_mot(result: SitToStandResult, folder: Path) -> Path:
    time, q = result.time_s(), result.stacked("q")
    keep = np.r_[True, np.diff(time) > 0]  # the phase boundary once
    columns = {
        name.removesuffix("_rotY"): np.degrees(row[keep])
        for name, row in zip(result.dof_names, q, strict=True)
    }
    return write_storage(folder / "sts.mot", time[keep], columns, True, "sit-to-stand")


def requirements(result: SitToStandResult) -> dict:
    """The support trajectories and forces a device must provide (module docstring)."""
    if not result.study.assistance:
        raise InputError(
            "requirements",
            "only an assisted sit-to-stand has support forces",
            "use level severely-impaired",
        )
    points = result.point_trajectories_m(result.study.assistance.points)
    forces = result.support_forces_n()
    return {
        "format": REQUIREMENTS_FORMAT,
        "version": REQUIREMENTS_VERSION,
        "subject": result.study.model.subject.to_dict(),
        "level": str(result.study.level),
        "converged": result.converged,
        "phases": [
            {"name": p.name, "duration_s": p.duration, "time_s": np.asarray(p.time).tolist()}
            for p in result.solution.phases
        ],
        "support_points": {
            point: {
                "position_m": points[point].T.tolist(),
                "force_n": forces[point].T.tolist(),
            }
            for point in result.study.assistance.points
        },
        "joint_angles_rad": {
            name: row.tolist()
            for name, row in zip(result.dof_names, result.stacked("q"), strict=True)
        },
        "chair": {"seat_x_m": result.study.chair.seat_x_m, "seat_z_m": result.study.chair.seat_z_m},
    }


def write_requirements(result: SitToStandResult, path: Path) -> Path:
    path.write_text(json.dumps(requirements(result), indent=1) + "\n")
    return path


def read_requirements(path: str | Path) -> dict:
    """Read a requirements file, checking its format, version and array lengths.

    Raises:
        InputError: naming the file and the field that is wrong.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise InputError("requirements", f"cannot be read: {error}", source=str(path)) from None
    if data.get("format") != REQUIREMENTS_FORMAT or data.get("version") != REQUIREMENTS_VERSION:
        raise InputError(
            "format",
            f"is {data.get('format')!r} version {data.get('version')!r}",
            f"expected {REQUIREMENTS_FORMAT} version {REQUIREMENTS_VERSION} (written by "
            "humoc sts --percentiles)",
            source=str(path),
        )
    nodes = sum(len(p["time_s"]) for p in data["phases"])
    for point, entry in data["support_points"].items():
        for key in ("position_m", "force_n"):
            if len(entry[key]) != nodes:
                raise InputError(
                    f"support_points.{point}.{key}",
                    f"has {len(entry[key])} rows for {nodes} nodes",
                    source=str(path),
                )
    return data


def durations_rows(
    cases: Sequence[tuple[str, SitToStandResult]], thesis: dict[str, tuple[float, float]]
) -> list[dict]:
    """Rows of Table 6.2/6.4 beside the thesis for ``(case name, result)`` pairs: durations
    [s], the thesis's durations and the ratios computed / thesis."""
    rows = []
    for case, result in cases:
        d = result.phase_durations_s
        reference = thesis.get(case)
        row = {
            "case": case,
            "preparation_s": d["preparation"],
            "transfer_s": d["transfer"],
            "total_s": d["preparation"] + d["transfer"],
        }
        if reference:
            row.update(
                {
                    "thesis_preparation_s": reference[0],
                    "thesis_transfer_s": reference[1],
                    "thesis_total_s": reference[0] + reference[1],
                    "ratio_preparation": d["preparation"] / reference[0],
                    "ratio_transfer": d["transfer"] / reference[1],
                    "ratio_total": (d["preparation"] + d["transfer"]) / sum(reference),
                }
            )
        rows.append(row)
    return rows


def write_rows(rows: list[dict], path: Path) -> Path:
    """Write dict rows as CSV (columns in first-seen order, floats to 4 significant digits)."""
    keys = list(dict.fromkeys(k for row in rows for k in row))
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, keys)
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in row.items()}
            )
    return path


# --- figures -----------------------------------------------------------------------------


def sequence_figure(result: SitToStandResult, frames: int = 7) -> Figure:
    """Fig. 6.3/6.5: stick figures at evenly spaced instants, side by side, with the chair
    and, when assisted, the support-force arrows (1 m per 1000 N)."""
    names = (*_STICK, *_ARM, "support_knee")
    trajectories = result.point_trajectories_m(tuple(dict.fromkeys(names)))
    forces = result.support_forces_n()
    support = result.point_trajectories_m(tuple(forces))
    time = result.time_s()
    picks = np.unique(np.linspace(0, time.size - 1, frames).round().astype(int))
    figure = Figure(figsize=(2.0 * len(picks), 3.4))
    axes = figure.add_subplot()
    chair = result.study.chair
    spacing = 0.9
    for column, k in enumerate(picks):
        dx = column * spacing
        front = trajectories["support_knee"][0, 0] - 0.05  # the seat ends short of the knees
        axes.plot([chair.seat_x_m - 0.1 + dx, front + dx], [chair.seat_z_m] * 2, color="0.6", lw=3)
        for chain, colour in ((_STICK, "k"), (_ARM, "tab:blue")):
            xs = [trajectories[n][0, k] + dx for n in chain]
            zs = [trajectories[n][1, k] for n in chain]
            axes.plot(xs, zs, "-o", color=colour, ms=2, lw=1.5)
        for point, force in forces.items():
            x, z = support[point][:, k]
            axes.arrow(
                x + dx,
                z,
                force[0, k] / 1000,
                force[1, k] / 1000,
                color="tab:red",
                width=0.004,
                length_includes_head=True,
            )
        axes.text(dx, -0.08, f"{time[k]:.2f} s", ha="center", fontsize=8)
    axes.set_aspect("equal")
    axes.set_axis_off()
    axes.set_title(f"{result.study.level}: {result.study.model.subject.name or ''}")
    return figure


def joint_figure(results: Sequence[SitToStandResult], variable: str, labels=None) -> Figure:
    """Fig. 6.6 (``variable="q"``, degrees) or 6.7 (``"tau"``, N m): one panel per joint,
    one line per result over normalised time (0 = start, 1 = standing)."""
    first = results[0]
    names = [n.removesuffix("_rotY") for n in first.dof_names]
    unit = "deg" if variable == "q" else "N m"
    figure = Figure(figsize=(11, 5.5))
    columns = 4
    panels = panel_grid(
        figure, len(names), columns, margins_in=(0.5, 0.2, 0.55, 0.35), gaps_in=(0.55, 0.45)
    )
    labels = labels or [str(r.study.level) for r in results]
    for result, label in zip(results, labels, strict=True):
        time = result.time_s()
        normalised = (time - time[0]) / (time[-1] - time[0])
        values = result.stacked(variable)
        if variable == "q":
            values = np.degrees(values)
        for axes, row in zip(panels, values, strict=False):
            axes.plot(normalised, row, label=label)
    for index, (axes, name) in enumerate(zip(panels, names, strict=False)):
        axes.set_title(f"{name} [{unit}]", fontsize=9)
        axes.grid(alpha=0.3)
        if index + columns >= len(panels):
            axes.set_xlabel("normalised time")
    panels[0].legend(fontsize=7)
    return figure


def support_figure(results: Sequence[SitToStandResult], labels=None) -> Figure:
    """Fig. 6.8: support forces over time (top) and the paths of their application points
    (bottom) for each assisted result."""
    labels = labels or [r.study.model.subject.name or str(i) for i, r in enumerate(results)]
    support = results[0].study.assistance.points
    figure = Figure(figsize=(4 * len(support), 6))
    grid = figure.subplots(2, len(support), squeeze=False)
    for result, label in zip(results, labels, strict=True):
        time = result.time_s() - result.time_s()[0]
        forces, points = result.support_forces_n(), result.point_trajectories_m(support)
        for column, point in enumerate(support):
            grid[0, column].plot(time, forces[point][0], label=f"{label} x")
            grid[0, column].plot(time, forces[point][1], "--", label=f"{label} z")
            grid[1, column].plot(points[point][0], points[point][1], label=label)
    for column, point in enumerate(support):
        grid[0, column].set_title(point.removeprefix("support_"), fontsize=9)
        grid[0, column].set_xlabel("time [s]")
        grid[0, column].set_ylabel("force [N]")
        grid[1, column].set_xlabel("x [m]")
        grid[1, column].set_ylabel("z [m]")
        grid[1, column].set_aspect("equal", adjustable="datalim")
        for axes in grid[:, column]:
            axes.grid(alpha=0.3)
    grid[0, 0].legend(fontsize=6, ncol=2)
    grid[1, 0].legend(fontsize=6)
    return figure
