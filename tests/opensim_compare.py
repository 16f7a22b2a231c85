"""humoc's side of the OpenSim round trip: runs ``opensim_probe.py`` in its own process and
compares what OpenSim computes with humoc's numbers (used by ``test_opensim_roundtrip.py`` and
``benchmarks/opensim_roundtrip.py``; figures in docs/opensim.md).
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import subprocess
import sys
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from humoc.mocap import (
    fill_gaps,
    inverse_kinematics,
    load_ik_result,
    load_trial,
    low_pass,
    read_storage,
    write_storage,
)
from humoc.mocap.inverse_kinematics import InverseKinematics
from humoc.mocap.opensim_files import read_trc
from humoc.mocap.trc_writer import write_trc
from humoc.model import DofKind
from humoc.ocp.solution import Solution

PROBE = Path(__file__).resolve().with_name("opensim_probe.py")
#: The weight of humoc's IK prior toward the neutral pose (its default) [m/rad].
HUMOC_NEUTRAL_WEIGHT_M_PER_RAD = (
    inspect.signature(InverseKinematics.solve).parameters["neutral_weight_m_per_rad"].default
)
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
        lines = check.stderr.strip().splitlines() or ["no message"]
        return f"import opensim fails here ({lines[-1]})"
    return None


def run_probe(request: dict, timeout_s: float = 900.0) -> dict:
    """Run one probe task (``opensim_probe.py``'s doc) and return its response."""
    with tempfile.TemporaryDirectory() as folder:
        asked, answer = Path(folder) / "request.json", Path(folder) / "response.json"
        asked.write_text(json.dumps(request))
        done = subprocess.run(  # in the scratch folder, where OpenSim leaves its opensim.log
            [sys.executable, str(PROBE), str(asked), str(answer)],
            capture_output=True,
            text=True,
            timeout=timeout_s,
            cwd=folder,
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


def inverse_dynamics_tool_on_nodes(folder: Path, out: Path) -> dict:
    """OpenSim's ``InverseDynamicsTool`` on ``reconstruction.mot`` as it is (splines through
    the 20 ms nodes across the impacts, no filter), compared at the nodes."""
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


def opensim_inverse_kinematics(
    ik_folder: Path,
    trial_path: Path,
    out: Path,
    window_s: tuple[float, float],
    accuracy: float | None = None,
    neutral_weight_m_per_rad: float = 0.0,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """OpenSim's ``InverseKinematicsTool`` on the markers humoc's IK fits (gaps filled, 6 Hz
    low-pass: the folder's ``markers.trc``, or written from the trial) with the folder's
    ``model.osim`` (every marker weight 1, the joints clamped to their ranges as humoc's IK
    bounds them, the pelvis free; ``accuracy``: the tool's, default OpenSim's 1e-5): time [s]
    and the coordinates as written (rotations in degrees). ``neutral_weight_m_per_rad`` > 0
    adds humoc's IK prior toward the neutral pose (the coordinates' default values) on the
    joint coordinates as coordinate tasks, their weight divided by the number of markers
    (OpenSim's marker error is a mean over the markers, humoc's a sum)."""
    markers = low_pass(fill_gaps(load_trial(trial_path).markers), 6.0)
    out.mkdir(parents=True, exist_ok=True)
    trc = ik_folder / "markers.trc"  # humoc ik writes it; the same markers written here else
    if not trc.is_file():
        trc = write_trc(out / "markers.trc", markers)
    model = load_ik_result(ik_folder).model
    labels = set(read_trc(trc).labels)
    used = [m.name for m in model.tree.markers if m.name in labels]
    response = run_probe(
        {
            "task": "inverse_kinematics",
            "model": str(ik_folder / "model.osim"),
            "markers": str(trc),
            "start": float(window_s[0]),
            "end": float(window_s[1]),
            "out": str(out / "opensim_ik.mot"),
            "marker_names": list(markers.labels),
            "free_joints": ["pelvis", "pelvis_translation"],
            "accuracy": accuracy,
            "coordinate_weights": {
                d.name: neutral_weight_m_per_rad**2 / len(used)
                for d in model.tree.dofs
                if neutral_weight_m_per_rad > 0 and not d.name.startswith("pelvis_")
            },
        }
    )
    motion = read_storage(response["file"])
    return motion.time_s, motion.columns


def humoc_ik_without_priors(ik_folder: Path, trial_path: Path) -> tuple[np.ndarray, dict]:
    """humoc's IK of the same markers and model with its two priors switched off (no pull
    toward the neutral pose, no smoothing toward the previous frame) and iterated to
    convergence: OpenSim's IK problem (weighted marker least squares within the bounds).
    Time [s], angles [deg]."""
    model = load_ik_result(ik_folder).model
    markers = low_pass(fill_gaps(load_trial(trial_path).markers), 6.0)
    result = inverse_kinematics(
        model,
        markers,
        smoothing_m_per_rad=0.0,
        neutral_weight_m_per_rad=0.0,
        max_iterations=200,
        tolerance=1e-9,
        step_tolerance=1e-9,
    )
    return result.time_s, {
        d.name: np.degrees(result.q[:, k])
        for k, d in enumerate(model.tree.dofs)
        if d.kind is DofKind.ROTATION
    }


def angle_errors(
    reference: tuple[np.ndarray, dict], opensim: tuple[np.ndarray, dict], window_s
) -> dict:
    """RMS over ``window_s`` of OpenSim's minus the reference's angle per rotational DoF
    [deg] (both in degrees, OpenSim's interpolated onto the reference's frames)."""
    time, columns = reference
    inside = (time >= window_s[0] - 1e-9) & (time <= window_s[1] + 1e-9)
    errors = {}
    for name, values in columns.items():
        if "_rot" not in name or name not in opensim[1]:
            continue
        theirs = np.interp(time[inside], opensim[0], opensim[1][name])
        errors[name] = float(np.sqrt(np.mean((theirs - values[inside]) ** 2)))
    return {
        "joint_rms_deg": errors,
        "worst_dof": max(errors, key=errors.get),
        "worst_deg": max(errors.values()),
        "all_rms_deg": float(np.sqrt(np.mean(np.square(list(errors.values()))))),
        "frames": int(inside.sum()),
    }


def inverse_kinematics_figures(ik_folder: Path, trial_path: Path, out: Path, window_s) -> dict:
    """OpenSim's IK (:func:`opensim_inverse_kinematics`) against humoc's ``ik.mot``: as it is,
    and with humoc's neutral-pose prior at its default weight; and, as it is, against humoc's
    IK without priors (:func:`humoc_ik_without_priors`)."""
    opensim = opensim_inverse_kinematics(ik_folder, trial_path, out / "plain", window_s)
    neutral = opensim_inverse_kinematics(
        ik_folder, trial_path, out / "neutral", window_s, None, HUMOC_NEUTRAL_WEIGHT_M_PER_RAD
    )
    written = read_storage(ik_folder / "ik.mot")
    humoc = (written.time_s, written.columns)
    return {
        "against_ik_mot": angle_errors(humoc, opensim, window_s),
        "with_neutral_prior_against_ik_mot": angle_errors(humoc, neutral, window_s),
        "against_ik_without_priors": angle_errors(
            humoc_ik_without_priors(ik_folder, trial_path), opensim, window_s
        ),
    }


def phase_motion(phase, start_s: float, step_s: float, pad_s: float):
    """A phase's motion between its nodes as humoc's implicit transcription defines it (the
    accelerations linear over each interval, so q is cubic), sampled every ``step_s`` or
    finer with every node on the grid, and continued ``pad_s`` beyond both ends by the end
    intervals' polynomials (so that a spline's end effects fall outside the phase): absolute
    times (m,) and q (m, nq)."""
    t = start_s + np.asarray(phase.time)
    q, qdot, qddot = (np.asarray(getattr(phase, v)) for v in ("q", "qdot", "qddot"))

    def cubic(j, s):  # interval j from its start node, s (k,) may lie outside [0, h]
        h = t[j + 1] - t[j]
        a0, a1 = qddot[:, j, None], qddot[:, j + 1, None]
        return (q[:, j, None] + s * qdot[:, j, None] + s**2 * a0 / 2 + s**3 * (a1 - a0) / (6 * h)).T

    times, rows = [], []
    before = np.arange(-pad_s, 0.0, step_s)
    times.append(t[0] + before)
    rows.append(cubic(0, before))
    for j in range(t.size - 1):
        h = t[j + 1] - t[j]
        s = np.linspace(0.0, h, max(1, int(np.ceil(h / step_s))) + 1)[:-1]
        times.append(t[j] + s)
        rows.append(cubic(j, s))
    last = t.size - 2
    after = np.arange(0.0, pad_s + 1e-12, step_s)
    times.append(t[-1] + after)
    rows.append(cubic(last, after + (t[-1] - t[last])))
    return np.concatenate(times), np.vstack(rows)


def inverse_dynamics_tool(folder: Path, out: Path, step_s: float = 1e-3, pad_s: float = 0.03):
    """OpenSim's ``InverseDynamicsTool`` (no filter) with the exported loads, run phase by phase
    on humoc's motion sampled every ``step_s`` (:func:`phase_motion`; one run per phase, as the
    velocities jump at the impacts between phases), compared at the nodes of
    ``reconstruction.mot``."""
    solution = Solution.load(folder / "solution.json")
    start = json.loads((folder / "results.json").read_text())["stride_s"][0]
    nodes = reconstruction_nodes(folder)
    names = list(nodes["dofs"])
    forces = np.full((nodes["time"].size, len(names)), np.nan)
    mass = None
    for k, phase in enumerate(solution.phases):
        time, q = phase_motion(phase, start, step_s, pad_s)
        place = out / f"phase_{k + 1}"
        place.mkdir(parents=True, exist_ok=True)
        motion = write_storage(
            place / "motion.mot", time, {n: q[:, i] for i, n in enumerate(names)}, False, "q"
        )
        t0, t1 = start + phase.time[0], start + phase.time[-1]
        response = run_probe(
            {
                "task": "inverse_dynamics_tool",
                "model": str(folder / "model.osim"),
                "coordinates": str(motion),
                "external_loads": str(folder / "external_loads.xml"),
                "start": float(t0 - pad_s / 2),
                "end": float(t1 + pad_s / 2),
                "filter_hz": -1.0,
                "out": str(place),
            }
        )
        mass = response["mass_kg"]
        stored = read_storage(response["file"])
        # this phase's nodes of reconstruction.mot: all but its last, unless it is the last
        final = k == len(solution.phases) - 1
        mine = (nodes["time"] >= t0 - 1e-9) & (
            nodes["time"] <= t1 + 1e-9 if final else nodes["time"] < t1 - 1e-9
        )
        for label, values in stored.columns.items():
            name = label.rsplit("_", 1)[0]
            if name in names:
                forces[mine, names.index(name)] = np.interp(
                    nodes["time"][mine], stored.time_s, values
                )
    if np.isnan(forces).any():
        raise RuntimeError("some nodes were not covered by a phase")
    return _torque_figures(names, forces, nodes, mass)
