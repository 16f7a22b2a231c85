"""The OpenSim round trip: humoc's models as ``.osim`` and a reconstruction's ground forces as
external loads, checked against humoc's own kinematics and dynamics (biorbd).

The file checks run everywhere. The OpenSim checks run where the ``opensim`` package imports
(OpenSim 4.6, the dev extra) and skip, saying why, elsewhere; OpenSim runs in its own process
(``opensim_probe.py``: its CasADi build cannot share a process with humoc's). Tolerances: forward
kinematics 1e-6 m; inverse dynamics at given states 1e-6 of the largest generalized force
(both evaluate the same rigid-body equations; the files carry 12 significant digits); on the
Plug-in-Gait walk the acceptance bands of docs/opensim.md (2 % of each joint's peak torque,
2 % body weight at the pelvis, 2 deg of joint angle).
"""

from __future__ import annotations

import dataclasses
import json
import types
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from humoc.anthropometry import PROSTHETIC_SHANKS, preset
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import Side, read_storage
from humoc.mocap.external_loads import AppliedLoad, write_external_loads
from humoc.mocap.ik_robust import DEFAULT_ROBUST, RobustReport, robust_weights
from humoc.mocap.ik_setup import effective_marker_weights, ik_setup_text, write_ik_setup
from humoc.mocap.inverse_kinematics import NEUTRAL_WEIGHT_M_PER_RAD, InverseKinematicsResult
from humoc.mocap.opensim_files import ground_reaction_columns, read_trc
from humoc.mocap.trc_writer import write_trc
from humoc.mocap.trial import MarkerTrajectories
from humoc.model import DofKind, build_gait_model, build_sts_model, prosthetic_variant
from humoc.model.osim import TRANSLATION_SUFFIX, osim_text, write_osim
from humoc.ocp.solution import PhaseSolution, Solution
from humoc.studies.gait_reconstruction import ReconstructionResult
from humoc.studies.gait_reconstruction.opensim import foot_loads, write_opensim_files
from humoc.workflows.ik import IKSettings
from humoc.workflows.reconstruction import reconstruct_trial
from opensim_compare import (
    inverse_dynamics_at_nodes,
    inverse_dynamics_tool,
    inverse_kinematics_figures,
    opensim_unavailable,
    read_ik_setup,
    run_probe,
    setup_problem_check,
)

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"
WALK = DATA / "btk_PiG_Motion-FlatFoot-Full.c3d"
STATIC = DATA / "btk_PiG_Calibration-FlatFoot-Full.c3d"

needs_opensim = pytest.mark.skipif(
    opensim_unavailable() is not None, reason=str(opensim_unavailable())
)


@pytest.fixture(scope="module")
def gait():
    return build_gait_model(preset("adult-female-average"))


def _models(gait):
    return {
        "gait3d": gait,
        "prosthetic3d": prosthetic_variant(gait, PROSTHETIC_SHANKS["transfem-gen1"]),
        "sts2d": build_sts_model(preset("elderly-male-p50")),
    }


def _random_poses(model, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    low, high = np.array([d.position_bounds for d in model.tree.dofs]).T
    return rng.uniform(low, high, (count, model.nq))


# --- the files, without OpenSim ------------------------------------------------------------


def test_osim_file_holds_the_tree(gait):
    root = ElementTree.fromstring(osim_text(gait.tree, "subject"))
    bodies = root.findall("./Model/BodySet/objects/Body")
    names = [b.get("name") for b in bodies]
    # every segment once, plus the massless frame carrying the pelvis translations
    assert names == ["pelvis" + TRANSLATION_SUFFIX] + [s.name for s in gait.tree.segments]
    assert sum(float(b.find("mass").text) for b in bodies) == pytest.approx(
        gait.tree.total_mass_kg, rel=1e-12
    )
    thigh = next(b for b in bodies if b.get("name") == "thigh_left")
    segment = gait.tree.segment("thigh_left")
    assert [float(v) for v in thigh.find("mass_center").text.split()] == list(segment.com)
    assert [float(v) for v in thigh.find("inertia").text.split()] == [*segment.inertia, 0, 0, 0]
    coordinates = root.findall(".//Coordinate")
    assert tuple(c.get("name") for c in coordinates) == gait.dof_names
    knee = next(c for c in coordinates if c.get("name") == "knee_right_rotY")
    assert [float(v) for v in knee.find("range").text.split()] == [0.03, 1.2]
    assert float(knee.find("default_value").text) == 0.03  # 0 moved into the range
    markers = {m.get("name") for m in root.findall(".//Marker")}
    assert markers == {p.name for p in (*gait.tree.markers, *gait.tree.contact_points)}
    # the hip's rotations in its Cardan order y, x, z
    hip = next(j for j in root.iter("CustomJoint") if j.get("name") == "hip_right")
    axes = [
        (t.get("name"), t.find("coordinates").text, t.find("axis").text)
        for t in hip.iter("TransformAxis")
    ]
    assert axes[:3] == [
        ("rotation1", "hip_right_rotY", "0 1 0"),
        ("rotation2", "hip_right_rotX", "1 0 0"),
        ("rotation3", "hip_right_rotZ", "0 0 1"),
    ]
    assert all(not text for _, text, _ in axes[3:])


def test_rigid_joints_become_weld_joints(gait):
    variant = _models(gait)["prosthetic3d"]
    root = ElementTree.fromstring(osim_text(variant.tree))
    welded = {j.get("name") for j in root.iter("WeldJoint")}
    assert {"head_weld", "upper_arm_right_weld", "forearm_left_weld"} <= welded
    assert len(root.findall(".//Coordinate")) == variant.nq == 23


def test_ik_model_clamps_its_joints(gait):
    """An IK model's joint coordinates are ranged by the IK's bounds and clamped, their
    default value 0 moved into them; the other coordinates keep the model's ranges."""
    clamp = {"knee_right_rotY": (0.0, 2.36), "hip_left_rotY": (-2.09, 0.52)}
    root = ElementTree.fromstring(osim_text(gait.tree, clamp=clamp))
    for coordinate in root.iter("Coordinate"):
        name = coordinate.get("name")
        low, high = (float(v) for v in coordinate.find("range").text.split())
        clamped = coordinate.find("clamped").text == "true"
        assert clamped == (name in clamp), name
        expected = clamp.get(name, gait.tree.dofs[gait.dof_names.index(name)].position_bounds)
        assert (low, high) == pytest.approx(expected), name
        assert float(coordinate.find("default_value").text) == min(max(0.0, low), high)
    with pytest.raises(ValueError, match="no DoF"):
        osim_text(gait.tree, clamp={"wrist_rotY": (0.0, 1.0)})
    with pytest.raises(ValueError, match="above"):
        osim_text(gait.tree, clamp={"knee_right_rotY": (1.0, 0.0)})


def test_effective_marker_weights_average_the_loss():
    """A marker's effective weight is its weight times the mean of the robust loss's weight
    of its residuals over its present frames; a dropped marker's is 0; plain least squares
    keeps the weights."""
    residuals = np.array(
        [[0.0, 0.03, 0.10], [0.0, 0.06, 0.10], [0.0, np.nan, 0.10], [0.0, 0.03, 0.10]]
    )
    result = InverseKinematicsResult(
        time_s=np.arange(4) / 100.0,
        q=np.zeros((4, 1)),
        dof_names=("x",),
        marker_names=("A", "B", "C"),
        residuals_m=residuals,
        iterations=np.ones(4, dtype=int),
        excluded_markers=("C",),
        robust=RobustReport(DEFAULT_ROBUST),
    )
    weights = effective_marker_weights(result, {"B": 2.0})
    # Cauchy at 3 cm: 1/2 at a residual of 3 cm, 1/5 at 6 cm
    assert weights == pytest.approx({"A": 1.0, "B": 2.0 * (0.5 + 0.2 + 0.5) / 3, "C": 0.0})
    np.testing.assert_allclose(robust_weights(np.array([0.03, 0.06]), DEFAULT_ROBUST), [0.5, 0.2])
    plain = dataclasses.replace(result, robust=None, excluded_markers=())
    assert effective_marker_weights(plain, {"B": 2.0}) == {"A": 1.0, "B": 2.0, "C": 1.0}


def test_ik_setup_holds_the_weights_and_the_prior():
    """The setup's marker tasks carry the weights (task off at 0), its coordinate tasks pull
    the joint coordinates toward their default values at s^2 / (sum of the marker weights),
    its files and time range are the IK folder's."""
    weights = {"LASI": 1.0, "LELB": 0.25, "LWRA": 0.0}
    text = ik_setup_text(weights, ("hip_right_rotY", "knee_right_rotY"), 0.02, (1.47, 4.61))
    tool = ElementTree.fromstring(text.split("\n", 1)[1]).find("InverseKinematicsTool")
    markers = {
        t.get("name"): (t.find("apply").text, float(t.find("weight").text))
        for t in tool.iter("IKMarkerTask")
    }
    assert markers == {"LASI": ("true", 1.0), "LELB": ("true", 0.25), "LWRA": ("false", 0.0)}
    coordinates = list(tool.iter("IKCoordinateTask"))
    assert [c.get("name") for c in coordinates] == ["hip_right_rotY", "knee_right_rotY"]
    for task in coordinates:
        assert float(task.find("weight").text) == pytest.approx(0.02**2 / 1.25, rel=1e-15)
        assert task.find("value_type").text == "default_value"
    assert tool.find("time_range").text == "1.47 4.61"
    assert tool.find("model_file").text == "model.osim"
    assert tool.find("marker_file").text == "markers.trc"
    without = ik_setup_text(weights, ("hip_right_rotY",), 0.0, (1.47, 4.61))
    assert "IKCoordinateTask" not in without
    with pytest.raises(InputError, match="positive weight"):
        ik_setup_text({"LASI": 0.0}, (), 0.02, (0.0, 1.0))
    with pytest.raises(InputError, match="ends before"):
        ik_setup_text(weights, (), 0.02, (1.0, 0.99))
    single = ElementTree.fromstring(ik_setup_text(weights, (), 0.02, (1.0, 1.0)).split("\n", 1)[1])
    assert single.find(".//time_range").text == "1.0 1.0"  # one frame


def test_external_loads_read_back_by_humoc(tmp_path):
    t = np.linspace(0.0, 0.1, 6)
    rng = np.random.default_rng(3)
    loads = {
        side: AppliedLoad(
            f"foot_{side}",
            rng.normal(size=(6, 3)),
            rng.normal(size=(6, 3)),
            rng.normal(size=(6, 3)),
        )
        for side in ("r", "l")
    }
    mot, xml = write_external_loads(tmp_path, t, loads)
    storage = read_storage(mot)
    groups = ground_reaction_columns(list(storage.columns))
    assert set(groups) == {"ground_r", "ground_l"}
    for side, load in loads.items():
        for role, values in (
            ("force", load.force_n),
            ("point", load.point_m),
            ("moment", load.torque_nm),
        ):
            read = np.column_stack([storage.columns[c] for c in groups[f"ground_{side}"][role]])
            np.testing.assert_allclose(read, values, rtol=1e-11, atol=1e-12)
    document = ElementTree.parse(xml).getroot()
    forces = document.findall(".//ExternalForce")
    assert [f.find("applied_to_body").text for f in forces] == ["foot_r", "foot_l"]
    assert document.find(".//datafile").text == mot.name
    with pytest.raises(ValueError, match="increase"):
        write_external_loads(tmp_path, t[::-1], loads)


def test_trc_written_for_opensim_reads_back(tmp_path):
    rng = np.random.default_rng(4)
    positions = rng.normal(0.0, 1.0, (5, 3, 3))
    positions[2, 0] = np.nan  # a gap
    positions[:, 2] = np.nan  # a marker never recorded: left out
    markers = MarkerTrajectories(("LASI", "RASI", "LPSI"), positions, 100.0, 1.5)
    trc = read_trc(write_trc(tmp_path / "m.trc", markers))
    assert trc.labels == ("LASI", "RASI") and trc.units == "m" and trc.rate_hz == 100.0
    np.testing.assert_allclose(trc.time_s, 1.5 + np.arange(5) / 100.0)
    np.testing.assert_allclose(trc.positions, positions[:, :2], atol=5e-7)
    assert np.isnan(trc.positions[2, 0]).all()


def _fake_result(model, nodes: int = 7, seed: int = 5) -> ReconstructionResult:
    """A two-phase 'reconstruction' at random states with random point forces: the right
    foot on heel and hallux, then the left foot on three points too (enough to test the loads,
    no solve)."""
    functions = ModelFunctions(model)
    rng = np.random.default_rng(seed)
    phases = []
    contacts = (
        (("heel_right", "x"), ("heel_right", "y"), ("heel_right", "z"), ("hallux_right", "z")),
        tuple((p, a) for p in ("heel_left", "hallux_left", "meta5_left") for a in "xyz")
        + (("heel_right", "z"),),
    )
    for index, axes in enumerate(contacts):
        q = _random_poses(model, nodes, seed + index).T * 0.5
        forces = rng.normal(0.0, 40.0, (len(axes), nodes))
        for row, (_, axis) in enumerate(axes):
            if axis == "z":
                forces[row] = rng.uniform(50.0, 400.0, nodes)
        phases.append(
            PhaseSolution(
                name=f"phase{index}",
                duration=0.1,
                time=0.1 * index + np.linspace(0.0, 0.1, nodes),
                q=q,
                qdot=rng.normal(size=(model.nq, nodes)),
                qddot=rng.normal(size=(model.nq, nodes)),
                tau=np.zeros((model.nq - 6, nodes)),
                contact_forces=forces,
                external_forces=np.zeros((0, nodes)),
                dof_names=model.dof_names,
                contact_axes=axes,
            )
        )
    solution = Solution("fake", True, 0, 0.0, {}, 0.0, phases)
    study = types.SimpleNamespace(functions=functions, model=model, start_s=1.0)
    return ReconstructionResult(study=study, solution=solution, wall_s=0.0)


def test_foot_loads_are_the_point_forces(gait):
    """Force, centre of pressure and free moment on a foot make the same wrench about the
    origin as its point forces, at every node."""
    result = _fake_result(gait)
    loads = foot_loads(result)
    functions = result.study.functions
    start = 0
    for phase in result.solution.phases:
        n = phase.q.shape[1]
        points = np.asarray(functions.marker_positions.map(n)(phase.q)).reshape(3, n, -1)
        for side in Side:
            force, moment = np.zeros((n, 3)), np.zeros((n, 3))
            for row, (name, axis) in enumerate(phase.contact_axes):
                if name.endswith(f"_{side}"):
                    f = np.zeros((n, 3))
                    f[:, "xyz".index(axis)] = phase.contact_forces[row]
                    force += f
                    moment += np.cross(points[:, :, functions.point_index(name)].T, f)
            load = loads[side]
            rows = slice(start, start + n)
            np.testing.assert_allclose(load.force_n[rows], force, atol=1e-9)
            about_origin = np.cross(load.point_m[rows], load.force_n[rows]) + load.torque_nm[rows]
            np.testing.assert_allclose(about_origin, moment, atol=1e-8)
            assert load.body == f"foot_{side}"
        start += n
    # the centre of pressure lies on the floor where the foot carries load
    assert np.all(loads[Side.LEFT].point_m[7:, 2] == 0.0)


def test_failed_solve_gets_the_model_without_loads(gait, tmp_path):
    result = _fake_result(gait)
    result.solution.phases[1].contact_forces[0, 2] = np.nan  # a diverged last iterate
    written = write_opensim_files(result, tmp_path)
    assert [p.name for p in written] == ["model.osim"]
    assert not (tmp_path / "external_loads.mot").exists()


# --- with OpenSim ---------------------------------------------------------------------------


@needs_opensim
@pytest.mark.parametrize("kind", ["gait3d", "prosthetic3d", "sts2d"])
def test_opensim_kinematics_equal_humocs(kind, gait, tmp_path):
    model = _models(gait)[kind]
    path = write_osim(model.tree, tmp_path / "model.osim", model.name)
    poses = _random_poses(model, 4, seed=11)
    response = run_probe({"task": "kinematics", "model": str(path), "poses": poses.tolist()})
    assert response["coordinates"] == list(model.dof_names)
    assert response["mass_kg"] == pytest.approx(model.tree.total_mass_kg, rel=1e-12)
    functions = ModelFunctions(model)
    for q, pose in zip(poses, response["poses"], strict=True):
        points = np.asarray(functions.marker_positions(q))
        for k, name in enumerate(functions.point_names):
            np.testing.assert_allclose(pose["markers"][name], points[:, k], atol=1e-6)
        np.testing.assert_allclose(
            pose["com"], np.asarray(functions.centre_of_mass(q)).ravel(), atol=1e-6
        )
        frames = np.asarray(functions.segment_frames(q)).reshape(-1, 4, 4)
        for segment, frame in zip(model.tree.segments, frames, strict=True):
            np.testing.assert_allclose(pose["bodies"][segment.name], frame[:3, 3], atol=1e-6)
            if segment.parent is not None:  # segment lengths: joint-to-joint distances
                length = np.linalg.norm(
                    np.subtract(pose["bodies"][segment.name], pose["bodies"][segment.parent])
                )
                assert length == pytest.approx(np.linalg.norm(segment.joint_position), abs=1e-6)


@needs_opensim
@pytest.mark.parametrize("kind", ["gait3d", "sts2d"])
def test_opensim_inverse_dynamics_equal_humocs(kind, gait, tmp_path):
    model = _models(gait)[kind]
    path = write_osim(model.tree, tmp_path / "model.osim", model.name)
    rng = np.random.default_rng(2)
    q = _random_poses(model, 3, seed=2)
    qdot, qddot = rng.normal(size=q.shape), rng.normal(size=q.shape)
    response = run_probe(
        {
            "task": "inverse_dynamics",
            "model": str(path),
            "external_loads": None,
            "time": [0.0, 0.1, 0.2],
            "q": q.tolist(),
            "qdot": qdot.tolist(),
            "qddot": qddot.tolist(),
        }
    )
    functions = ModelFunctions(model)
    for k in range(3):
        humoc = np.asarray(functions.inverse_dynamics(q[k], qdot[k], qddot[k])).ravel()
        scale = np.abs(humoc).max()
        np.testing.assert_allclose(response["forces"][k], humoc, atol=1e-6 * scale)


@needs_opensim
def test_opensim_applies_the_exported_loads_as_humoc(gait, tmp_path):
    """OpenSim's inverse dynamics with the exported external loads equals humoc's
    M qddot + h - J^T f at every node, pelvis rows included."""
    result = _fake_result(gait)
    write_opensim_files(result, tmp_path)
    functions = result.study.functions
    keep = np.flatnonzero(np.r_[np.diff(result.time_s) > 1e-9, True])
    humoc, states = [], {"q": [], "qdot": [], "qddot": []}
    for phase in result.solution.phases:
        rows = functions.axis_rows(phase.contact_axes)
        for k in range(phase.q.shape[1]):
            q, qdot, qddot = phase.q[:, k], phase.qdot[:, k], phase.qddot[:, k]
            jacobian = np.asarray(rows(q, qdot)[1])
            force = np.asarray(functions.inverse_dynamics(q, qdot, qddot)).ravel()
            humoc.append(force - jacobian.T @ phase.contact_forces[:, k])
            for name, value in (("q", q), ("qdot", qdot), ("qddot", qddot)):
                states[name].append(value)
    humoc = np.asarray(humoc)[keep]
    response = run_probe(
        {
            "task": "inverse_dynamics",
            "model": str(tmp_path / "model.osim"),
            "external_loads": str(tmp_path / "external_loads.xml"),
            "time": result.time_s[keep].tolist(),
            **{name: np.asarray(v)[keep].tolist() for name, v in states.items()},
        }
    )
    np.testing.assert_allclose(response["forces"], humoc, atol=1e-6 * np.abs(humoc).max())


def _ik_folder_of_poses(model, poses, folder, weights, shift=None) -> Path:
    """An IK folder OpenSim can run: model.osim (the joints clamped to their bounds),
    markers.trc placed by the model at ``poses`` (n, nq) at 100 Hz (``shift``: marker name
    and displacement [m] added to it) and ik_setup.xml with ``weights`` and no prior."""
    functions = ModelFunctions(model)
    names = [m.name for m in model.tree.markers]
    columns = [functions.point_index(n) for n in names]
    positions = np.stack([np.asarray(functions.marker_positions(q))[:, columns].T for q in poses])
    if shift is not None:
        positions[:, names.index(shift[0])] += shift[1]
    folder.mkdir()
    write_trc(folder / "markers.trc", MarkerTrajectories(tuple(names), positions, 100.0, 0.0))
    joints = {d.name: d.position_bounds for d in model.tree.dofs if not d.name.startswith("pelvis")}
    write_osim(model.tree, folder / "model.osim", model.name, clamp=joints)
    time = (0.0, (len(poses) - 1) / 100.0)
    write_ik_setup(folder / "ik_setup.xml", {n: weights.get(n, 1.0) for n in names}, [], 0.0, time)
    return folder


@needs_opensim
def test_ik_setup_runs_in_opensim_from_its_folder(gait, tmp_path):
    """OpenSim's IK tool run from a written setup (its model and markers named relative to
    its folder) on markers the model itself placed finds the poses that placed them, to
    OpenSim's own convergence (found: 2.2 deg at worst, in the feet's, hips' and arms' axial
    rotations, where its solver stops early; humoc's IK of the same TRC: 5e-4 deg); a marker
    whose task is off changes nothing however far it is moved, one at weight 1 pulls the
    fit."""
    low, high = np.array([d.position_bounds for d in gait.tree.dofs]).T
    middle = np.clip(0.0, low, high)
    middle[gait.dof_names.index("pelvis_transZ")] = 0.9
    amplitude = np.random.default_rng(7).uniform(-0.15, 0.15, gait.nq)
    time = np.arange(5) / 100.0
    poses = middle + amplitude * np.sin(4.0 * np.pi * time)[:, None]
    poses = np.clip(poses, low + 0.05, high - 0.05)
    moved = ("LWRA", np.array([0.1, 0.0, 0.0]))
    runs = {}
    for name, weights, shift in (
        ("exact", {"LWRA": 0.0}, None),
        ("moved, task off", {"LWRA": 0.0}, moved),
        ("moved, weight 1", {}, moved),
    ):
        folder = _ik_folder_of_poses(gait, poses, tmp_path / name, weights, shift)
        response = run_probe(
            {
                "task": "inverse_kinematics_setup",
                "setup": str(folder / "ik_setup.xml"),
                "out": str(tmp_path / f"{name}.mot"),
            }
        )
        motion = read_storage(response["file"])
        np.testing.assert_allclose(motion.time_s, time, atol=1e-9)
        runs[name] = np.column_stack([motion.columns[d] for d in gait.dof_names])
    rotation = np.array([d.kind is DofKind.ROTATION for d in gait.tree.dofs])
    truth = np.where(rotation, np.degrees(poses), poses)
    error = np.abs(runs["exact"] - truth)
    assert error[:, rotation].max() < 2.5  # degrees
    assert error[:, ~rotation].max() < 1e-3  # metres
    np.testing.assert_allclose(runs["moved, task off"], runs["exact"], atol=1e-9)
    assert np.abs(runs["moved, weight 1"] - runs["exact"])[:, rotation].max() > 1.0


# --- the Plug-in-Gait walk: reconstruction, then OpenSim's ID and IK ------------------------


@pytest.fixture(scope="module")
def pig_reconstruction(tmp_path_factory):
    if not WALK.is_file():
        pytest.skip(f"recording not found: {WALK}")
    out = tmp_path_factory.mktemp("opensim_pig") / "recon"
    out.mkdir()
    # humoc reconstruct's defaults, the subject taken as female (as in docs/opensim.md)
    results = reconstruct_trial(WALK, out, static=STATIC, ik_settings=IKSettings(sex="female"))
    assert results["converged"]
    return out


@needs_opensim
@pytest.mark.slow
def test_reconstruction_folder_opens_in_opensim(pig_reconstruction):
    folder = pig_reconstruction
    for name in ("model.osim", "external_loads.mot", "external_loads.xml", "ik/model.osim"):
        assert (folder / name).is_file(), name
    figures = inverse_dynamics_at_nodes(folder)
    # the same equations at the same states: agreement to round-off of the files
    assert figures["worst_joint_percent"] < 1e-3
    assert figures["pelvis_force_max_percent_bw"] < 1e-3
    assert figures["nodes"] == len(read_storage(folder / "reconstruction.mot").time_s)


@needs_opensim
@pytest.mark.slow
def test_opensim_inverse_dynamics_tool_on_the_reconstruction(pig_reconstruction, tmp_path):
    """InverseDynamicsTool with the exported loads on humoc's motion sampled at 1 ms between
    the nodes, phase by phase: within 2 % of each joint's peak torque (RMS over the stride),
    pelvis residual forces under 2 % body weight (docs/opensim.md)."""
    tool = inverse_dynamics_tool(pig_reconstruction, tmp_path / "id")
    assert tool["worst_joint_percent"] < 2.0, tool["joint_torque_rms_percent_of_peak"]
    assert tool["pelvis_force_max_percent_bw"] < 2.0


@needs_opensim
@pytest.mark.slow
def test_ik_setup_states_humocs_problem(pig_reconstruction):
    """The exported ik_setup.xml is humoc's IK problem in OpenSim's terms: humoc's IK of the
    setup's problem (its constant weights and neutral-pose prior, no smoothing) ends where
    OpenSim's IK solver, started there, stays (found: 3e-9 deg), with the same marker
    distances."""
    results = json.loads((pig_reconstruction / "results.json").read_text())
    ik_folder = Path(results["ik"])
    setup = read_ik_setup(ik_folder / "ik_setup.xml")
    dropped = json.loads((ik_folder / "results.json").read_text())["markers_dropped"]
    assert dropped and not set(dropped) & set(setup["marker_weights"])  # LWRA's task is off
    assert len(setup["marker_weights"]) == 34
    assert setup["time_range_s"] == pytest.approx(
        read_storage(ik_folder / "ik.mot").time_s[[0, -1]]
    )
    check = setup_problem_check(ik_folder, tuple(results["stride_s"]))
    assert check["frames"] == 11
    assert check["neutral_weight_m_per_rad"] == pytest.approx(NEUTRAL_WEIGHT_M_PER_RAD, rel=1e-9)
    assert check["max_rotation_change_deg"] < 1e-5, check
    assert check["max_translation_change_m"] < 1e-7, check
    assert check["max_squared_marker_gap_m2"] < 1e-9, check
    np.testing.assert_allclose(check["opensim_cost"], check["humoc_cost"], rtol=1e-9)


@needs_opensim
@pytest.mark.slow
def test_opensim_inverse_kinematics_on_the_recording(pig_reconstruction, tmp_path):
    """InverseKinematicsTool run from the exported ik_setup.xml (humoc's effective marker
    weights, its neutral-pose prior as coordinate tasks, model.osim's joints clamped to
    humoc's IK bounds) over the recording, against humoc's ik.mot over the stride
    (docs/opensim.md): within 2 deg RMS on every rotational DoF (found: 1.50 deg at worst, the
    left foot's roll). Without the coordinate tasks, the same outside the DoFs the markers
    hardly see (the feet's roll, and the axial rotation of an arm whose wrist marker humoc
    dropped)."""
    results = json.loads((pig_reconstruction / "results.json").read_text())
    ik_folder = Path(results["ik"])
    ik = inverse_kinematics_figures(ik_folder, WALK, tmp_path / "ik", tuple(results["stride_s"]))
    setup = ik["setup_against_ik_mot"]
    assert len(setup["joint_rms_deg"]) == 31
    # found 1.50 deg (ankle_left_rotX) and 0.57 deg over all; the acceptance is 2 deg
    assert setup["worst_deg"] < 1.7, setup["joint_rms_deg"]
    assert setup["all_rms_deg"] < 0.7, setup["joint_rms_deg"]
    # What is left of it is OpenSim's solver on the setup's own problem (found 1.64 deg at
    # worst), which stops a little above the minimum (found: median 0.05 %, at most 0.31 %)
    same = ik["setup_against_humoc_of_the_setup"]
    assert same["worst_deg"] < 1.9, same["joint_rms_deg"]
    excess = ik["tool_cost_excess"]
    assert 0.0 <= excess["median_percent"] < 0.1, excess
    assert excess["max_percent"] < 0.5, excess
    # The weights matter: with every kept marker at weight 1, the left arm's axial rotation
    # is 3.0 deg off (found)
    unit = ik["unit_weights_against_ik_mot"]["joint_rms_deg"]
    assert unit["shoulder_left_rotZ"] > 2.5, unit
    dropped = json.loads((ik_folder / "results.json").read_text())["markers_dropped"]
    sides = {"left" if name.startswith("L") else "right" for name in dropped}
    unseen = {"ankle_right_rotX", "ankle_left_rotX"} | {f"shoulder_{s}_rotZ" for s in sides}
    plain = ik["without_prior_against_ik_mot"]["joint_rms_deg"]
    # found 1.68 deg at worst outside those (ankle_left_rotY)
    assert max(v for k, v in plain.items() if k not in unseen) < 1.9, str(plain)
    free = ik["without_prior_against_ik_without_priors"]["joint_rms_deg"]
    # found 1.13 deg (ankle_right_rotY)
    assert max(v for k, v in free.items() if k not in unseen) < 1.4, str(free)
