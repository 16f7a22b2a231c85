"""Files and figures of device designs (thesis Tables 7.1/7.3, Figs. 7.4 and 7.7-7.9).

In the output folder:

* ``parameters.csv``: one row per design parameter: ``symbol, description, unit, initial,
  optimised`` and, where the thesis prints one, ``thesis`` (Table 7.1 gives the nurse's
  optimum in the device's own frame); the rollator's ``initial`` is Table 7.3's prototype,
  ``restored`` the reach-restored prototype that the optimum is compared with, and
  ``thesis_optimised`` Table 7.3's optimum; lengths and coordinates in metres.
* ``motion_<scenario>.csv``: one row per node of both phases (the boundary node once per
  phase): ``time_s, phase``, joint angles ``<joint>_deg`` (the dependent MTS3 / Joint 3
  included), velocities ``<joint>_deg_s``, torques per side ``<joint>_nm``; the rollator adds
  per-side actuator forces ``actuator<i>_n``, velocities ``actuator<i>_m_s`` and lengths
  ``actuator<i>_m``.
* figures ``joints`` (angles, velocities, torques per side of every scenario, Fig. 7.4/7.7),
  ``design`` (the initial beside the optimised design at the first, middle and last node of
  each scenario with the desired support paths, Fig. 7.8) and, for the rollator,
  ``actuators`` (Fig. 7.9), as PNG and SVG.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from humoc.figures import save_figure
from humoc.model.devices import TABLE_7_3_INITIAL, TABLE_7_3_OPTIMISED, per_side
from humoc.studies.device_design import PHASES, DesignResult
from humoc.studies.sit_to_stand_files import write_rows

#: Table 7.1 (nurse optimum, the device's own frame) [m].
TABLE_7_1 = {
    "AS1_x": -0.0010,
    "AS1_z": 0.9498,
    "MTS1_x": -0.2979,
    "MTS1_z": 0.8837,
    "l1": 0.2095,
    "l2": 0.2524,
    "l3": 0.2096,
    "l4": 0.1741,
    "l5": 0.1602,
}

DESCRIPTIONS = {
    "l1": "lever 1 length",
    "l2": "lever 2 length",
    "l3": "lever 3 length",
    "l4": "lever 4 length",
    "l5": "lever 5 length",
    "l6": "lever 6 (knee support) length",
    "AS1_x": "horizontal coordinate of actuator AS1",
    "AS1_z": "vertical coordinate of actuator AS1",
    "MTS1_x": "horizontal coordinate of actuator MTS1",
    "MTS1_z": "vertical coordinate of actuator MTS1",
    "KS1_x": "horizontal coordinate of actuator KS1",
    "KS1_z": "vertical coordinate of actuator KS1",
    "joint1_x": "horizontal coordinate of Joint 1 (ground)",
    "joint1_z": "vertical coordinate of Joint 1 (ground)",
    "A_x": "horizontal coordinate of A (ground)",
    "A_z": "vertical coordinate of A (ground)",
    "B_x": "horizontal coordinate of B (Joint 1 frame)",
    "B_z": "vertical coordinate of B (Joint 1 frame)",
    "C_x": "horizontal coordinate of C (Joint 1 frame)",
    "C_z": "vertical coordinate of C (Joint 1 frame)",
    "D_x": "horizontal coordinate of D (Joint 2 frame)",
    "D_z": "vertical coordinate of D (Joint 2 frame)",
    "s_act1": "actuator 1 stroke",
    "s_act2": "actuator 2 stroke",
}


def parameter_rows(optimised: DesignResult, initial: DesignResult) -> list[dict]:
    """Rows of Table 7.1/7.3: initial and optimised parameters [m], the thesis's values."""
    device = optimised.design.device
    rollator = device.dependent_joint == "joint3"
    rows = []
    for i, name in enumerate(device.parameter_names):
        row = {
            "symbol": name,
            "description": f"segment {name[1]} length"
            if rollator and name in ("l1", "l2")
            else DESCRIPTIONS.get(name, name.replace("_", " ")),
            "unit": "m",
            "initial": float(initial.parameters[i]),
        }
        if rollator:
            row["initial"] = TABLE_7_3_INITIAL[i]
            row["restored"] = float(initial.parameters[i])
        row["optimised"] = float(optimised.parameters[i])
        if rollator:
            row["thesis_optimised"] = TABLE_7_3_OPTIMISED[i]
        elif name in TABLE_7_1:
            row["thesis"] = TABLE_7_1[name]
        rows.append(row)
    return rows


def scenario_table(result: DesignResult, scenario) -> dict[str, np.ndarray]:
    """Columns of ``motion_<scenario>.csv`` (module docstring), SI units except degrees."""
    device = result.design.device
    q, qdot = result.stacked(scenario, "q"), result.stacked(scenario, "qdot")
    tau = result.per_side_torques_nm(scenario)
    columns: dict[str, np.ndarray] = {"time_s": result.time_s(scenario)}
    for name, values in device.joint_angles(q).items():
        columns[f"{name}_deg"] = np.degrees(values)
    for name, values in device.joint_angles(qdot).items():
        columns[f"{name}_deg_s"] = np.degrees(values)
    for name, values in zip(device.dof_names, tau, strict=True):
        columns[f"{name}_nm"] = values
    actuators = result.actuator_motion(scenario)
    for i, (force, speed, length) in enumerate(
        zip(actuators["force_n"], actuators["velocity_m_s"], actuators["length_m"], strict=True)
    ):
        columns[f"actuator{i + 1}_n"] = per_side(force)
        columns[f"actuator{i + 1}_m_s"] = speed
        columns[f"actuator{i + 1}_m"] = length
    return columns


def write_motion_csv(result: DesignResult, scenario, path: Path) -> Path:
    columns = scenario_table(result, scenario)
    phases = [PHASES[0]] * scenario.node_counts[0] + [PHASES[1]] * scenario.node_counts[1]
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time_s", "phase", *list(columns)[1:]])
        for k, phase in enumerate(phases):
            row = [f"{columns['time_s'][k]:.6f}", phase]
            row += [f"{values[k]:.6g}" for name, values in columns.items() if name != "time_s"]
            writer.writerow(row)
    return path


def joints_figure(result: DesignResult) -> Figure:
    """Fig. 7.4/7.7: joint angles, velocities and per-side torques of every scenario."""
    device = result.design.device
    names = [*device.dof_names, device.dependent_joint]
    figure = Figure(figsize=(2.6 * len(names), 7.0))
    grid = figure.subplots(3, len(names), sharex=True)
    for scenario in result.design.scenarios:
        table = scenario_table(result, scenario)
        time = table["time_s"]
        for column, name in enumerate(names):
            grid[0, column].plot(time, table[f"{name}_deg"], label=scenario.name)
            grid[1, column].plot(time, table[f"{name}_deg_s"])
            if f"{name}_nm" in table:
                grid[2, column].plot(time, table[f"{name}_nm"])
    for column, name in enumerate(names):
        grid[0, column].set_title(name, fontsize=9)
        if name == device.dependent_joint:
            grid[2, column].set_visible(False)
            grid[1, column].set_xlabel("time [s]")
        else:
            grid[2, column].set_xlabel("time [s]")
        for axes in grid[:, column]:
            axes.grid(alpha=0.3)
    for row, unit in enumerate(("angle [deg]", "velocity [deg/s]", "torque per side [N m]")):
        grid[row, 0].set_ylabel(unit, fontsize=8)
    grid[0, 0].legend(fontsize=6)
    return figure


def _draw(axes, result: DesignResult, title: str) -> None:
    device, p = result.design.device, result.parameters
    colours = ("tab:blue", "tab:orange", "tab:green")
    for scenario in result.design.scenarios:
        for source, _ in result.design.supports.values():
            path = scenario.positions_m[source]
            axes.plot(path[0], path[1], color="0.7", lw=0.8)
    scenario = result.design.scenarios[len(result.design.scenarios) // 2]
    q = result.stacked(scenario, "q")
    for k, colour in zip((0, q.shape[1] // 2, q.shape[1] - 1), colours, strict=True):
        points = np.asarray(device.marker_positions(q[:, k], p))
        for chain in device.drawing_chains:
            xs = [points[0, device.point_index(n)] for n in chain]
            zs = [points[2, device.point_index(n)] for n in chain]
            axes.plot(xs, zs, "-o", color=colour, ms=3, lw=2 if len(chain) > 2 else 1)
    if hasattr(device, "wheel_contacts_x"):  # the rollator's base on its wheels
        wheels = np.asarray(device.wheel_contacts_x(p)).ravel()
        axes.plot(wheels, [0.03, 0.03], "-", color="0.3", lw=3)
        axes.plot(wheels, [0.03, 0.03], "o", color="0.3", ms=8, mfc="white")
    axes.set_title(f"{title} ({scenario.name}: first, middle, last node)", fontsize=9)
    axes.set_aspect("equal")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("z [m]")
    axes.grid(alpha=0.3)


def design_figure(initial: DesignResult, optimised: DesignResult) -> Figure:
    """Fig. 7.8: the initial beside the optimised design, desired support paths in grey (the
    rollator's initial design is the reach-restored prototype)."""
    figure = Figure(figsize=(11, 5))
    left, right = figure.subplots(1, 2, sharex=True, sharey=True)
    restored = hasattr(initial.design, "prototype")
    _draw(left, initial, "restored prototype" if restored else "initial design")
    _draw(right, optimised, "optimised design")
    return figure


def actuator_figure(result: DesignResult) -> Figure:
    """Fig. 7.9: per-side actuator forces and velocities of every scenario."""
    figure = Figure(figsize=(10, 4))
    forces, speeds = figure.subplots(1, 2, sharex=True)
    for scenario in result.design.scenarios:
        table = scenario_table(result, scenario)
        for i in (1, 2):
            style = "-" if i == 1 else "--"
            forces.plot(
                table["time_s"], table[f"actuator{i}_n"], style, label=f"{scenario.name} {i}"
            )
            speeds.plot(table["time_s"], table[f"actuator{i}_m_s"], style)
    forces.set_ylabel("force per side [N]")
    speeds.set_ylabel("velocity [m/s]")
    for axes in (forces, speeds):
        axes.set_xlabel("time [s]")
        axes.grid(alpha=0.3)
    forces.legend(fontsize=6)
    return figure


def write_design(optimised: DesignResult, initial: DesignResult, folder: Path) -> list[Path]:
    """Write every file of the module docstring into ``folder`` (created)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = [write_rows(parameter_rows(optimised, initial), folder / "parameters.csv")]
    for scenario in optimised.design.scenarios:
        paths.append(write_motion_csv(optimised, scenario, folder / f"motion_{scenario.name}.csv"))
    paths += save_figure(joints_figure(optimised), folder, "joints")
    paths += save_figure(design_figure(initial, optimised), folder, "design")
    if optimised.actuator_motion(optimised.design.scenarios[0])["force_n"].size:
        paths += save_figure(actuator_figure(optimised), folder, "actuators")
    return paths
