"""humoc's side of the OpenSim round trip: runs ``opensim_probe.py`` in its own process and
compares what OpenSim computes with humoc's numbers (used by ``test_opensim_roundtrip.py`` and
``benchmarks/opensim_roundtrip.py``; figures in docs/opensim.md).
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from humoc.mocap import fill_gaps, load_trial, low_pass, read_storage
from humoc.ocp.solution import Solution

PROBE = Path(__file__).with_name("opensim_probe.py")
GRAVITY = 9.81
#: The pelvis's six DoFs: unactuated, their OpenSim generalized forces are the residuals.
PELVIS_FORCES = ("pelvis_transX", "pelvis_transY", "pelvis_transZ")
PELVIS_MOMENTS = ("pelvis_rotY", "pelvis_rotX", "pelvis_rotZ")


@cache
def opensim_unavailable() -> str | None:
    """Why OpenSim cannot run here, or ``None`` where it can."""
    if importlib.util.find_spec("opensim") is None:
        return "the opensim package is not installed (pip install opensim, Python 3.11)"
    check = subprocess.run(
        [sys.executable, "-c", "import opensim"], capture_output=True, text=True, timeout=120
    )
    if check.returncode != 0:
        return f"import opensim fails: {check.stderr.strip().splitlines()[-1:]}"
    return None


def run_probe(request: dict, timeout_s: float = 900.0) -> dict:
    """Run one probe task (``opensim_probe.py``'s doc) and return its response."""
    with tempfile.TemporaryDirectory() as folder:
        asked, answer = Path(folder) / "request.json", Path(folder) / "response.json"
        asked.write_text(json.dumps(request))
        done = subprocess.run(
            [sys.executable, str(PROBE), str(asked), str(answer)],
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
        if done.returncode != 0:
            raise RuntimeError(
                f"OpenSim probe {request['task']} failed (exit {done.returncode}):\n"
                f"{done.stderr[-3000:]}{done.stdout[-3000:]}"
            )
        return json.loads(answer.read_text())


def relative_rms_percent(opensim: np.ndarray, humoc: np.ndarray) -> float:
    """RMS of the difference in % of the largest |humoc| value (0 where humoc is all zero)."""
    peak = float(np.abs(humoc).max())
    rms = float(np.sqrt(np.mean((opensim - humoc) ** 2)))
    return 100.0 * rms / peak if peak > 0 else 0.0


def reconstruction_nodes(folder: Path) -> dict:
    """The nodes of a reconstruction folder, as in ``reconstruction.mot`` (at an impact the
    node after it): absolute time [s], q, qdot, qddot (n, nq), the DoF names, and humoc's
    joint torques by DoF name (n,) [N m]."""
    solution = Solution.load(folder / "solution.json")
    results = json.loads((folder / "results.json").read_text())
    phases = solution.phases
    time = results["stride_s"][0] + np.concatenate([p.time for p in phases])
    keep = np.flatnonzero(np.r_[np.diff(time) > 1e-9, True])
    stacked = {v: np.hstack([getattr(p, v) for p in phases])[:, keep].T for v in ("q", "qdot")}
    stacked["qddot"] = np.hstack([p.qddot for p in phases])[:, keep].T
    tau = np.hstack([p.tau for p in phases])[:, keep].T
    sto = read_storage(folder / "reconstruction.sto")
    actuated = [c[: -len("_tau")] for c in sto.columns if c.endswith("_tau")]
    if len(actuated) != tau.shape[1]:
        raise ValueError(f"{folder}: {len(actuated)} torque columns, {tau.shape[1]} controls")
    return {
        "time": time[keep],
        **stacked,
        "dofs": tuple(phases[0].dof_names),
        "tau": {name: tau[:, k] for k, name in enumerate(actuated)},
    }


def _torque_figures(names, forces: np.ndarray, nodes: dict, mass_kg: float) -> dict:
    index = {n: k for k, n in enumerate(names)}
    joints = {
        name: relative_rms_percent(forces[:, index[name]], humoc)
        for name, humoc in nodes["tau"].items()
    }
    weight = mass_kg * GRAVITY
    pelvis = np.linalg.norm(forces[:, [index[n] for n in PELVIS_FORCES]], axis=1)
    moments = np.abs(forces[:, [index[n] for n in PELVIS_MOMENTS]])
    return {
        "joint_torque_rms_percent_of_peak": joints,
        "worst_joint": max(joints, key=joints.get),
        "worst_joint_percent": max(joints.values()),
        "pelvis_force_max_percent_bw": 100.0 * float(pelvis.max()) / weight,
        "pelvis_force_rms_percent_bw": 100.0 * float(np.sqrt(np.mean(pelvis**2))) / weight,
        "pelvis_moment_max_nm": float(moments.max()),
        "nodes": int(forces.shape[0]),
    }


def inverse_dynamics_at_nodes(folder: Path) -> dict:
    """OpenSim's ``InverseDynamicsSolver`` at humoc's states with the exported loads."""
    nodes = reconstruction_nodes(folder)
    response = run_probe(
        {
            "task": "inverse_dynamics",
            "model": str(folder / "model.osim"),
            "external_loads": str(folder / "external_loads.xml"),
            "time": nodes["time"].tolist(),
            **{v: nodes[v].tolist() for v in ("q", "qdot", "qddot")},
        }
    )
    if tuple(response["coordinates"]) != nodes["dofs"]:
        raise ValueError("the model's coordinates are not the solution's DoFs")
    forces = np.asarray(response["forces"])
    return _torque_figures(response["coordinates"], forces, nodes, response["mass_kg"])


def inverse_dynamics_tool(folder: Path, out: Path) -> dict:
    """OpenSim's ``InverseDynamicsTool`` on ``reconstruction.mot`` (splines through the nodes,
    no filter), compared at the nodes."""
    nodes = reconstruction_nodes(folder)
    response = run_probe(
        {
            "task": "inverse_dynamics_tool",
            "model": str(folder / "model.osim"),
            "coordinates": str(folder / "reconstruction.mot"),
            "external_loads": str(folder / "external_loads.xml"),
            "start": float(nodes["time"][0]),
            "end": float(nodes["time"][-1]),
            "filter_hz": -1.0,
            "out": str(out),
        }
    )
    stored = read_storage(response["file"])
    columns = {}
    for label, values in stored.columns.items():
        name = label.rsplit("_", 1)[0]  # <coordinate>_moment or <coordinate>_force
        columns[name] = np.interp(nodes["time"], stored.time_s, values)
    names = list(nodes["dofs"])
    forces = np.column_stack([columns[n] for n in names])
    return _torque_figures(names, forces, nodes, response["mass_kg"])


def write_trc(path: Path, markers) -> Path:
    """``markers`` (:class:`humoc.mocap.MarkerTrajectories`) as a TRC in metres, in humoc's
    frame (x forward, y left, z up); a gap is an empty field."""
    labels = markers.labels
    n = markers.n_frames
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{markers.rate_hz:g}\t{markers.rate_hz:g}\t{n}\t{len(labels)}\tm\t{markers.rate_hz:g}"
        f"\t1\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(labels) + "\t\t",
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(labels) + 1)),
    ]
    for frame, t in enumerate(markers.time_s):
        cells = [str(frame + 1), f"{t:.6f}"]
        for value in markers.positions_m[frame].ravel():
            cells.append("" if not np.isfinite(value) else f"{value:.6f}")
        lines.append("\t".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def inverse_kinematics(
    ik_folder: Path, trial_path: Path, out: Path, window_s: tuple[float, float] | None = None
) -> dict:
    """OpenSim's ``InverseKinematicsTool`` on the markers humoc's IK fitted (gaps filled, 6 Hz
    low-pass), with the exported model (joints clamped to humoc's IK bounds, the pelvis free),
    against humoc's ``ik.mot``: RMS per rotational DoF over ``window_s`` (default: the whole
    trial) [deg]."""
    markers = low_pass(fill_gaps(load_trial(trial_path).markers), 6.0)
    out.mkdir(parents=True, exist_ok=True)
    trc = write_trc(out / "markers.trc", markers)
    humoc = read_storage(ik_folder / "ik.mot")
    start, end = window_s or (float(humoc.time_s[0]), float(humoc.time_s[-1]))
    response = run_probe(
        {
            "task": "inverse_kinematics",
            "model": str(ik_folder / "model.osim"),
            "markers": str(trc),
            "start": start,
            "end": end,
            "out": str(out / "opensim_ik.mot"),
            "marker_names": list(markers.labels),
            "free_joints": ["pelvis", "pelvis_translation"],
        }
    )
    opensim = read_storage(response["file"])
    inside = (humoc.time_s >= start - 1e-9) & (humoc.time_s <= end + 1e-9)
    errors = {}
    for name, values in humoc.columns.items():
        if "_rot" not in name or name not in opensim.columns:
            continue
        theirs = np.interp(humoc.time_s[inside], opensim.time_s, opensim.columns[name])
        errors[name] = float(np.sqrt(np.mean((theirs - values[inside]) ** 2)))
    return {
        "joint_rms_deg": errors,
        "worst_dof": max(errors, key=errors.get),
        "worst_deg": max(errors.values()),
        "all_rms_deg": float(np.sqrt(np.mean(np.square(list(errors.values()))))),
        "frames": int(inside.sum()),
        "marker_rms_m": response.get("marker_rms_m"),
    }
