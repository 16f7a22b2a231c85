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
from xml.etree import ElementTree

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
from humoc.mocap.ik_files import MOTION_FILE
from humoc.mocap.ik_setup import SETUP_FILE
from humoc.mocap.inverse_kinematics import InverseKinematics, window
from humoc.mocap.opensim_files import read_trc
from humoc.mocap.trial import MarkerTrajectories
from humoc.model import DofKind
from humoc.ocp.solution import Solution

PROBE = Path(__file__).resolve().with_name("opensim_probe.py")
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


def read_ik_setup(path: Path) -> dict:
    """What an IK setup file (humoc's ``ik_setup.xml``) asks for: the applied marker tasks'
    weights, the applied coordinate tasks' weights (by name), the time range [s], and the
    model and marker files (absolute)."""
    tool = ElementTree.parse(path).getroot().find("InverseKinematicsTool")

    def applied(tag):
        return {
            task.get("name"): float(task.find("weight").text)
            for task in tool.iter(tag)
            if task.find("apply").text.strip() == "true"
        }

    return {
        "marker_weights": applied("IKMarkerTask"),
        "coordinate_weights": applied("IKCoordinateTask"),
        "time_range_s": tuple(float(v) for v in tool.find("time_range").text.split()),
        "model": path.parent / tool.find("model_file").text,
        "markers": path.parent / tool.find("marker_file").text,
    }


def opensim_inverse_kinematics(
    ik_folder: Path,
    out: Path,
    *,
    without_coordinate_tasks: bool = False,
    unit_marker_weights: bool = False,
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """OpenSim's ``InverseKinematicsTool`` run from the folder's ``ik_setup.xml`` as written
    (humoc's effective marker weights, its neutral-pose prior as coordinate tasks, the trial's
    time range, ``model.osim`` with the joints clamped to the IK's bounds, ``markers.trc``),
    optionally with the coordinate tasks off or every marker task at weight 1: time [s] and
    the coordinates as written (rotations in degrees)."""
    out.mkdir(parents=True, exist_ok=True)
    response = run_probe(
        {
            "task": "inverse_kinematics_setup",
            "setup": str(ik_folder / SETUP_FILE),
            "out": str(out / "opensim_ik.mot"),
            "without_coordinate_tasks": without_coordinate_tasks,
            "unit_marker_weights": unit_marker_weights,
        }
    )
    motion = read_storage(response["file"])
    return motion.time_s, motion.columns


def _trc_markers(path: Path) -> MarkerTrajectories:
    """A TRC file in metres as humoc's marker trajectories (the data OpenSim's IK reads)."""
    trc = read_trc(path)
    if trc.units != "m":
        raise ValueError(f"{path}: units {trc.units}, expected m")
    return MarkerTrajectories(trc.labels, trc.positions, trc.rate_hz, float(trc.time_s[0]))


def humoc_ik_without_priors(ik_folder: Path, trial_path: Path) -> tuple[np.ndarray, dict]:
    """humoc's IK of the same markers and model with its two priors switched off (no pull
    toward the neutral pose, no smoothing toward the previous frame) and iterated to
    convergence (robust, as humoc ik). Time [s], angles [deg]."""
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


def humoc_ik_of_the_setup(ik_folder: Path, window_s) -> dict:
    """humoc's IK of the problem ``ik_setup.xml`` states: the setup's constant marker weights,
    plain least squares, its coordinate tasks as the neutral-pose prior (``s^2 = w_c * sum of
    the marker weights``), no smoothing, iterated to convergence, on ``markers.trc`` over
    ``window_s``. Returns the setup (:func:`read_ik_setup`), the solver, the markers of the
    window, the result and ``s`` [m/rad]."""
    setup = read_ik_setup(ik_folder / SETUP_FILE)
    model = load_ik_result(ik_folder).model
    results = json.loads((ik_folder / "results.json").read_text())
    weights = {m.name: setup["marker_weights"].get(m.name, 0.0) for m in model.tree.markers}
    total = sum(setup["marker_weights"].values())
    coordinate = set(setup["coordinate_weights"].values())
    if len(coordinate) != 1:
        raise ValueError("the setup's coordinate tasks have different weights")
    neutral = float(np.sqrt(coordinate.pop() * total))
    markers = _trc_markers(setup["markers"])
    inside = np.flatnonzero(
        (markers.time_s >= window_s[0] - 1e-9) & (markers.time_s <= window_s[1] + 1e-9)
    )
    markers = window(markers, slice(int(inside[0]), int(inside[-1]) + 1))
    solver = InverseKinematics(
        model, markers.labels, weights=weights, joint_range=results["joint_range"]
    )
    result = solver.solve(
        markers,
        robust=None,
        smoothing_m_per_rad=0.0,
        neutral_weight_m_per_rad=neutral,
        max_iterations=200,
        tolerance=1e-12,
        step_tolerance=1e-10,
    )
    return {
        "setup": setup,
        "solver": solver,
        "markers": markers,
        "result": result,
        "neutral_weight_m_per_rad": neutral,
    }


def setup_problem_check(ik_folder: Path, window_s, count: int = 11) -> dict:
    """Whether ``ik_setup.xml`` states the problem humoc solves: humoc's IK of it
    (:func:`humoc_ik_of_the_setup`), then OpenSim's IK solver started at ``count`` of those
    poses spread over the window. Where both minimise the same function, OpenSim stays where
    humoc ended. Returns the largest change OpenSim makes to a rotational coordinate [deg]
    and a translation [m], the largest difference of a squared marker distance between the
    two tools at OpenSim's poses [m^2], the neutral weight [m/rad], and humoc's and OpenSim's
    cost per frame in humoc's form at their poses."""
    solved = humoc_ik_of_the_setup(ik_folder, window_s)
    setup, solver, humoc = solved["setup"], solved["solver"], solved["result"]
    neutral = solved["neutral_weight_m_per_rad"]
    model = solver.model
    picked = np.unique(np.linspace(0, humoc.n_frames - 1, count).round().astype(int))
    response = run_probe(
        {
            "task": "inverse_kinematics_assemble",
            "model": str(setup["model"]),
            "markers": str(setup["markers"]),
            "time": humoc.time_s[picked].tolist(),
            "start_q": humoc.q[picked].tolist(),
            "marker_weights": setup["marker_weights"],
            "coordinate_weights": setup["coordinate_weights"],
            "accuracy": 1e-9,
        }
    )
    if tuple(response["coordinates"]) != model.dof_names:
        raise ValueError("the model's coordinates are not humoc's DoFs")
    opensim = np.asarray(response["q"])
    change = opensim - humoc.q[picked]
    rotations = np.array([d.kind is DofKind.ROTATION for d in model.tree.dofs])
    positions = solved["markers"].positions_m[:, solver.label_columns]
    joints = np.array([not name.startswith("pelvis_") for name in model.dof_names])
    squared_gap, costs = 0.0, []
    for row, k in enumerate(picked):
        theirs = response["squared_marker_errors"][row]
        for q, kind in ((humoc.q[k], "humoc"), (opensim[row], "opensim")):
            squared = np.sum((solver.kinematics.positions(q) - positions[k]) ** 2, axis=1)
            prior = neutral**2 * np.sum((q - solver.neutral)[joints] ** 2)
            costs.append((kind, float(solver.weights @ squared + prior)))
            if kind == "opensim":
                ours = dict(zip(solver.marker_names, squared, strict=True))
                squared_gap = max(squared_gap, max(abs(ours[n] - v) for n, v in theirs.items()))
    return {
        "frames": int(picked.size),
        "neutral_weight_m_per_rad": neutral,
        "max_rotation_change_deg": float(np.degrees(np.abs(change[:, rotations]).max())),
        "max_translation_change_m": float(np.abs(change[:, ~rotations]).max()),
        "max_squared_marker_gap_m2": float(squared_gap),
        "humoc_cost": [c for kind, c in costs if kind == "humoc"],
        "opensim_cost": [c for kind, c in costs if kind == "opensim"],
    }


def _setup_cost(solved: dict, q: np.ndarray, frame: int) -> float:
    """The cost of the setup's problem in humoc's form (sum of weighted squared marker
    distances plus the neutral-pose prior) [m^2] at pose ``q`` in frame ``frame`` of the
    window."""
    solver = solved["solver"]
    positions = solved["markers"].positions_m[frame, solver.label_columns]
    squared = np.sum((solver.kinematics.positions(q) - positions) ** 2, axis=1)
    joints = np.array([not name.startswith("pelvis_") for name in solver.model.dof_names])
    prior = np.sum((q - solver.neutral)[joints] ** 2)
    return float(solver.weights @ squared + solved["neutral_weight_m_per_rad"] ** 2 * prior)


def tool_cost_excess(solved: dict, opensim: tuple[np.ndarray, dict]) -> dict:
    """Frame by frame over the window of ``solved`` (:func:`humoc_ik_of_the_setup`), the
    setup's cost at the poses of OpenSim's tool (``opensim``: time, columns in degrees and
    metres) over its minimum (humoc's poses), in % of the minimum: median and largest, and at
    the frame where a rotational DoF differs most, which DoF, by how much [deg], and the
    excess there."""
    result = solved["result"]
    names = result.dof_names
    rotation = np.array(["_rot" in n for n in names])
    excess, worst = [], (0.0, "", 0.0, 0.0)
    for k, t in enumerate(result.time_s):
        row = int(np.argmin(np.abs(opensim[0] - t)))
        values = np.array([opensim[1][n][row] for n in names])
        q = np.where(rotation, np.radians(values), values)
        minimum = _setup_cost(solved, result.q[k], k)
        excess.append(100.0 * (_setup_cost(solved, q, k) - minimum) / minimum)
        gap = np.degrees(np.abs(q - result.q[k]))[rotation]
        if gap.max() > worst[0]:
            worst = (float(gap.max()), names[int(np.flatnonzero(rotation)[gap.argmax()])], t, k)
    return {
        "median_percent": float(np.median(excess)),
        "max_percent": float(np.max(excess)),
        "worst_dof": worst[1],
        "worst_difference_deg": worst[0],
        "worst_time_s": float(worst[2]),
        "excess_at_worst_percent": float(excess[worst[3]]),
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
    """OpenSim's IK from the folder's ``ik_setup.xml`` (:func:`opensim_inverse_kinematics`)
    over the whole trial, compared with humoc's ``ik.mot`` over ``window_s``: as written, with
    its coordinate tasks off (no neutral-pose prior), with unit marker weights (the fit of every
    kept marker alike); as written against humoc's IK of the setup's own problem
    (:func:`humoc_ik_of_the_setup`: what is left is OpenSim's solver); and, without the
    coordinate tasks, against humoc's IK without priors (:func:`humoc_ik_without_priors`)."""
    written = read_storage(ik_folder / MOTION_FILE)
    humoc = (written.time_s, written.columns)
    setup = opensim_inverse_kinematics(ik_folder, out / "setup")
    plain = opensim_inverse_kinematics(ik_folder, out / "plain", without_coordinate_tasks=True)
    unit = opensim_inverse_kinematics(ik_folder, out / "unit", unit_marker_weights=True)
    solved = humoc_ik_of_the_setup(ik_folder, window_s)
    fit = solved["result"]
    rotations = [k for k, d in enumerate(fit.dof_names) if "_rot" in d]
    same = (fit.time_s, {fit.dof_names[k]: np.degrees(fit.q[:, k]) for k in rotations})
    return {
        "tool_cost_excess": tool_cost_excess(solved, setup),
        "ik_mot_against_humoc_of_the_setup": angle_errors(same, humoc, window_s),
        "setup_against_ik_mot": angle_errors(humoc, setup, window_s),
        "setup_against_humoc_of_the_setup": angle_errors(same, setup, window_s),
        "without_prior_against_ik_mot": angle_errors(humoc, plain, window_s),
        "unit_weights_against_ik_mot": angle_errors(humoc, unit, window_s),
        "without_prior_against_ik_without_priors": angle_errors(
            humoc_ik_without_priors(ik_folder, trial_path), plain, window_s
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
