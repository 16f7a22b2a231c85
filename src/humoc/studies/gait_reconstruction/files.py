"""Files and figures of a gait reconstruction (thesis §5.3).

In the output folder:

* ``reconstruction.mot``: generalized coordinates at the nodes as an OpenSim storage
  (``inDegrees=yes``: rotations in degrees, pelvis translations in m; at an impact the node
  after it), on the trial's clock.
* ``reconstruction.sto``: per node, ``<dof>_u`` velocities (rad/s, m/s), ``<dof>_tau`` joint
  torques (N m; pelvis rows absent: unactuated) and the ground force on each foot
  ``ground_force_{r,l}_v{x,y,z}`` (N, on the subject) with its centre of pressure
  ``ground_force_{r,l}_p{x,y,z}`` (m; 0 where the foot carries under 20 N).
* ``solution.json``: the engine's solution (:mod:`humoc.ocp.solution`), last iterate when
  the solver failed.
* ``grf_validation.csv``: ``foot, axis, r, rmse_n, rmse_percent_bw, peak_model_s,
  peak_measured_s, nodes, plates`` and ``cop_x``/``cop_y`` rows (``rmse_n`` holds the CoP
  RMSE in m there), or one line saying why there is none.
* ``joint_errors.csv``: ``dof, rms_deg`` per rotational DoF against IK.
* ``stages.csv``: ``stage, contacts_right, contacts_left, impact, initial_start_s,
  initial_duration_s, lower_s, upper_s, intervals, solved_duration_s``.
* figures ``joint_angles`` (reconstruction vs IK) and ``ground_forces`` (vs plates) as PNG
  and SVG.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from humoc.figures import panel_grid
from humoc.mocap import Side, write_storage
from humoc.stability.contact import foot_loads
from humoc.studies.gait_reconstruction.result import ReconstructionResult

_LETTER = {Side.RIGHT: "r", Side.LEFT: "l"}


def _unique_nodes(result: ReconstructionResult) -> np.ndarray:
    """Indices of the stacked nodes with distinct times (at an impact the node after it)."""
    t = result.time_s
    return np.flatnonzero(np.r_[np.diff(t) > 1e-9, True])


def write_motion(result: ReconstructionResult, folder: Path) -> list[Path]:
    keep = _unique_nodes(result)
    t = result.time_s[keep]
    dofs = result.study.model.tree.dofs
    q, qdot = result.stacked("q")[:, keep], result.stacked("qdot")[:, keep]
    angles = {
        d.name: np.degrees(q[i]) if d.kind == "rotation" else q[i] for i, d in enumerate(dofs)
    }
    mot = write_storage(folder / "reconstruction.mot", t, angles, True, "gait reconstruction")
    columns = {f"{d.name}_u": qdot[i] for i, d in enumerate(dofs)}
    tau = result.stacked("tau")[:, keep]
    for row, dof in enumerate(result.study.functions.actuated):
        columns[f"{dofs[dof].name}_tau"] = tau[row]
    forces = result.foot_forces_n()
    cops = result.foot_centre_of_pressure_m()
    for side in (Side.RIGHT, Side.LEFT):
        for i, axis in enumerate("xyz"):
            columns[f"ground_force_{_LETTER[side]}_v{axis}"] = forces[side][keep, i]
        for i, axis in enumerate("xyz"):
            columns[f"ground_force_{_LETTER[side]}_p{axis}"] = np.nan_to_num(cops[side][keep, i])
    sto = write_storage(folder / "reconstruction.sto", t, columns, False, "gait reconstruction")
    return [mot, sto]


def write_grf_validation(validation: dict, path: Path) -> Path:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        if not validation.get("available"):
            writer.writerow(["validation"])
            writer.writerow([f"none: {validation.get('reason', 'no foot on a plate')}"])
            return path
        writer.writerow(
            [
                "foot",
                "axis",
                "r",
                "rmse_n",
                "rmse_percent_bw",
                "peak_model_s",
                "peak_measured_s",
                "nodes",
                "plates",
            ]
        )
        for foot, entry in validation["feet"].items():
            if not entry.get("available"):
                writer.writerow([foot, "", "", "", "", "", "", "", entry.get("reason", "")])
                continue
            plates = " ".join(entry["plates"])
            for axis in "xyz":
                value = entry[axis]
                writer.writerow(
                    [
                        foot,
                        axis,
                        f"{value['r']:.4f}",
                        f"{value['rmse_n']:.2f}",
                        f"{100 * value['rmse_bw']:.2f}",
                        f"{value.get('peak_model_s', float('nan')):.3f}",
                        f"{value.get('peak_measured_s', float('nan')):.3f}",
                        entry["nodes"],
                        plates,
                    ]
                )
            for axis, value in entry.get("cop_rmse_m", {}).items():
                writer.writerow([foot, f"cop_{axis}", "", f"{value:.4f}", "", "", "", "", plates])
    return path


def write_joint_errors(result: ReconstructionResult, path: Path) -> Path:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["dof", "rms_deg"])
        for name, value in result.joint_errors_deg().items():
            writer.writerow([name, f"{value:.4f}"])
        writer.writerow(["all", f"{result.joint_rms_deg():.4f}"])
    return path


def write_stages(result: ReconstructionResult, path: Path) -> Path:
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [
                "stage",
                "contacts_right",
                "contacts_left",
                "impact",
                "initial_start_s",
                "initial_duration_s",
                "lower_s",
                "upper_s",
                "intervals",
                "solved_duration_s",
            ]
        )
        for stage, phase in zip(result.study.stages, result.solution.phases, strict=True):
            writer.writerow(
                [
                    stage.name,
                    stage.support.get(Side.RIGHT) or "",
                    stage.support.get(Side.LEFT) or "",
                    int(stage.spec.impact),
                    f"{stage.start_s:.4f}",
                    f"{stage.duration_s:.4f}",
                    f"{stage.lower_s:.4f}",
                    f"{stage.upper_s:.4f}",
                    stage.intervals,
                    f"{phase.duration:.4f}",
                ]
            )
    return path


# --- figures --------------------------------------------------------------------------------


def joint_figure(result: ReconstructionResult) -> Figure:
    """Every DoF: the reconstruction (nodes) against the inverse kinematics."""
    study = result.study
    dofs = study.model.tree.dofs
    columns = 6
    rows = -(-len(dofs) // columns)
    figure = Figure(figsize=(3.0 * columns, 1.8 * rows + 0.6))
    t = result.time_s
    q = result.stacked("q")
    inside = (study.ik_time_s >= t[0] - 1e-9) & (study.ik_time_s <= t[-1] + 1e-9)
    panels = panel_grid(
        figure,
        len(dofs),
        columns,
        title="joint angles [deg] / pelvis translations [m] vs time [s]",
    )
    for i, (dof, axes) in enumerate(zip(dofs, panels, strict=True)):
        scale = np.degrees(1.0) if dof.kind == "rotation" else 1.0
        axes.plot(study.ik_time_s[inside], scale * study.ik_q[inside, i], "k-", lw=1, label="IK")
        axes.plot(t, scale * q[i], "C0.-", lw=1, ms=2, label="reconstruction")
        axes.set_title(dof.name, fontsize=8)
        axes.tick_params(labelsize=6)
    panels[0].legend(fontsize=6)
    return figure


def ground_force_figure(result: ReconstructionResult, plates, assignment: dict) -> Figure:
    """Each foot's ground force (x, y, z) against its plates' (when any)."""
    figure = Figure(figsize=(12, 6))
    panels = panel_grid(figure, 6, 3, margins_in=(0.6, 0.25, 0.35, 0.3), gaps_in=(0.6, 0.45))
    t = result.time_s
    forces = result.foot_forces_n()
    sides = {name: Side(side) for name, side in assignment.items()}
    dense = np.linspace(t[0], t[-1], 400)
    loads = foot_loads(plates, sides, dense) if plates else {}
    for row, side in enumerate((Side.RIGHT, Side.LEFT)):
        for column, axis in enumerate("xyz"):
            axes = panels[3 * row + column]
            if side in loads:
                axes.plot(dense, loads[side].force_n[:, column], "k-", lw=1, label="plates")
            axes.plot(t, forces[side][:, column], "C1.-", lw=1, ms=2, label="reconstruction")
            axes.set_title(f"{side} foot, F{axis} [N]", fontsize=9)
            axes.tick_params(labelsize=7)
    panels[0].legend(fontsize=7)
    return figure
