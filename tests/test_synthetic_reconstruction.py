"""The stride reconstruction (thesis ch. 5) on the synthetic walk, run as the batch's
reconstruction step: the motion and plates come from the model itself, so the reconstructed
motion can be held to the true joint angles and its forces to the plates.

One cohort of three synthetic trials on a 2-worker local cluster: S01 with force plates, S02
the same walk without plates (validation skipped), S03 cut before its first complete stride
(the reconstruction fails on its events; the others go on). The grid is coarsened to 40 ms
nodes (the default is 20 ms), which keeps each solve near 13 s (34 iterations) on an idle
core."""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pyarrow.parquet as pq
import pytest

from humoc.batch import PIPELINE, discover_cohort, reconstruction_step, run_cohort, select_steps
from humoc.batch.pipeline import finished_steps, read_outcome
from humoc.cli.main import EXIT_BAD_INPUT, main
from humoc.dynamics import ModelFunctions
from humoc.mocap import load_ik_result, load_trial, read_storage
from humoc.mocap.synthetic import (
    noisy_markers,
    synthetic_walk,
    write_static_c3d,
    write_truth,
    write_walk_c3d,
)
from humoc.report import build_report
from humoc.studies.gait_reconstruction import ReconstructionSettings

REDUCED = ReconstructionSettings(node_spacing_s=0.04)
IK_STEP, ANALYSIS_STEP = PIPELINE[0], PIPELINE[1]
STEPS = (IK_STEP, reconstruction_step(REDUCED))


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk()


@pytest.fixture(scope="module")
def batch(walk, tmp_path_factory):
    cohort = tmp_path_factory.mktemp("synthetic_cohort")
    (cohort / "cohort.json").write_text(json.dumps({"defaults": {"sex": "male"}}))
    for subject, trial in (
        ("S01", walk),
        ("S02", dataclasses.replace(walk, plates=())),
        ("S03", dataclasses.replace(walk, events=[e for e in walk.events if e.time_s < 1.09])),
    ):
        positions = noisy_markers(trial)[: 110 if subject == "S03" else None]
        write_walk_c3d(trial, cohort / subject / "walk.c3d", positions)
        write_static_c3d(walk.model, cohort / subject / "static.c3d")
    write_truth(walk, cohort / "walk_truth.mot")
    out = tmp_path_factory.mktemp("synthetic_batch") / "out"
    result = run_cohort(cohort, out, workers=2, steps=STEPS)
    return cohort, out, result


def _reconstruction(out, trial="S01/walk") -> dict:
    return json.loads((out / trial / "reconstruction" / "results.json").read_text())


@pytest.mark.slow
def test_reconstruction_of_the_synthetic_stride_converges_near_the_truth(batch):
    cohort, out, _ = batch
    r = _reconstruction(out)
    # the stride of the most plate events: right toe off to right toe off, all three plates
    assert r["stride_events"]["toe_off_A"]["side"] == "right"
    assert r["stride_s"][1] - r["stride_s"][0] == pytest.approx(1.259, abs=0.03)  # one cycle
    assert r["converged"] and r["solver_status"] == "Solve_Succeeded"
    assert r["max_defect"] < 1e-6 and r["pelvis_residual_max"] < 1e-6
    assert r["min_vertical_contact_force_n"] > -1e-3  # unilateral contacts
    assert r["joint_rms_deg"] < 2.5  # against the IK (1.92 deg at 40 ms nodes, `humoc synthetic`)
    # against the joint angles that generated the markers (2.06 deg RMS at 20 ms nodes, the
    # demo's)
    motion = read_storage(out / "S01/walk/reconstruction/reconstruction.mot")
    truth = read_storage(cohort / "walk_truth.mot")
    errors = [
        np.sqrt(
            np.mean((values - np.interp(motion.time_s, truth.time_s, truth.columns[name])) ** 2)
        )
        for name, values in motion.columns.items()
        if "trans" not in name
    ]
    assert np.sqrt(np.mean(np.square(errors))) < 3.0


@pytest.mark.slow
def test_synthetic_plates_carry_the_model_motion_and_the_reconstruction_follows(batch):
    """The plates' total vertical force is m (a_com,z + g) of the walking model (so the IK
    motion reproduces it); the reconstruction is held to the plates per foot, over the stride
    (40 ms nodes, the IK of `humoc synthetic`'s walk: r 0.84 / 0.87, RMSE 21 / 21 % body
    weight)."""
    cohort, out, _ = batch
    trial = load_trial(cohort / "S01" / "walk.c3d")
    ik = load_ik_result(out / "S01/walk/ik")
    gravity = ik.model.tree.gravity_m_s2
    weight = trial.mass_kg * gravity
    functions = ModelFunctions(ik.model)
    com = np.asarray(functions.centre_of_mass.map(ik.result.q.shape[0])(ik.result.q.T)).T
    t = ik.result.time_s
    from_motion = trial.mass_kg * (np.gradient(np.gradient(com[:, 2], t), t) + gravity)
    r = _reconstruction(out)
    start, end = r["stride_s"]
    inside = (t >= start) & (t <= end)
    plates = sum(np.interp(t, p.time_s, np.nan_to_num(p.force_n[:, 2])) for p in trial.force_plates)
    assert np.corrcoef(plates[inside], from_motion[inside])[0, 1] > 0.9
    assert np.sqrt(np.mean((plates - from_motion)[inside] ** 2)) < 0.1 * weight
    assert np.mean(plates[inside]) == pytest.approx(weight, rel=0.03)  # a periodic stride
    validation = r["grf_validation"]
    assert validation["available"] and set(validation["plate_assignment"].values()) == {
        "left",
        "right",
    }
    for side in ("left", "right"):
        assert validation["vertical_r"][side] > 0.75
        assert validation["vertical_rmse_bw"][side] < 0.3
    states = read_storage(out / "S01/walk/reconstruction/reconstruction.sto")
    total = states.columns["ground_force_r_vz"] + states.columns["ground_force_l_vz"]
    span = states.time_s[-1] - states.time_s[0]
    mean = np.trapezoid(total, states.time_s) / span  # impacts' impulses are a few N s
    assert mean == pytest.approx(weight, rel=0.1)  # measured 0.95 body weight


@pytest.mark.slow
def test_batch_table_failures_and_a_trial_without_plates(batch):
    _, out, result = batch
    assert result.finished == ("S01/walk", "S02/walk")
    assert result.failed == ("S03/walk",)
    failed = read_outcome(out / "S03/walk")
    assert failed["failed_step"] == "reconstruction" and failed["error_kind"] == "input"
    assert "no complete stride" in failed["error"]
    assert (out / "S03/walk/ik/ik.mot").is_file()  # the step before it is kept

    no_plates = _reconstruction(out, "S02/walk")
    assert no_plates["converged"] and no_plates["joint_rms_deg"] < 2.5
    assert not no_plates["grf_validation"]["available"]
    assert "plate" in no_plates["grf_validation"]["reason"]

    rows = {(r["trial"], r["side"]): r for r in pq.read_table(out / "cohort.parquet").to_pylist()}
    s01 = _reconstruction(out)
    for side in ("left", "right"):
        row = rows[("S01/walk", side)]
        assert row["reconstruction_converged"] is True
        assert row["reconstruction_joint_rms_deg"] == pytest.approx(s01["joint_rms_deg"])
        assert row["reconstruction_wall_s"] == pytest.approx(s01["wall_s"])
        assert row["reconstruction_stride_start_s"] == pytest.approx(s01["stride_s"][0])
        assert row["reconstruction_vertical_r"] == pytest.approx(
            s01["grf_validation"]["vertical_r"][side]
        )
        assert row["reconstruction_vertical_rmse_bw"] == pytest.approx(
            s01["grf_validation"]["vertical_rmse_bw"][side]
        )
        row = rows[("S02/walk", side)]
        assert row["reconstruction_converged"] is True
        assert row["reconstruction_grf_validated"] is False
        assert row["reconstruction_vertical_r"] is None
        row = rows[("S03/walk", side)]
        assert row["failed_step"] == "reconstruction" and row["reconstruction_converged"] is None
        assert row["ik_frames"] == 110


@pytest.mark.slow
def test_the_report_shows_the_reconstruction(batch):
    _, out, _ = batch
    page = build_report([out / "S01/walk/reconstruction"])
    for title in (
        "Dynamic reconstruction (reconstruction)",
        "Reconstructed joint angles, velocities and torques",
        "Reconstructed against measured ground reaction forces",
    ):
        assert title in page
    joints = page.split('<section id="reconstruct-reconstruction-joints">', 1)[1]
    joints = joints.split("</section>", 1)[0]
    assert len(re.findall("data:image/png;base64", joints)) == 3  # angles, velocities, torques
    assert "no inverse kinematics beside" not in joints  # the IK overlay was found
    assert "ground_forces.png not found" not in page


@pytest.mark.slow
def test_a_rerun_keeps_the_finished_steps(batch):
    cohort, out, _ = batch
    solved = (out / "S01/walk/reconstruction/results.json").stat().st_mtime_ns
    steps = select_steps("ik,analysis,reconstruction", (IK_STEP, ANALYSIS_STEP, *STEPS[1:]))
    again = run_cohort(cohort, out, workers=2, steps=steps)
    assert again.skipped == () and again.failed == ("S03/walk",)
    outcome = read_outcome(out / "S01/walk")
    assert outcome["status"] == "ok"
    assert outcome["steps"]["ik"]["reused"] and outcome["steps"]["reconstruction"]["reused"]
    assert not outcome["steps"]["analysis"]["reused"]
    assert (out / "S01/walk/reconstruction/results.json").stat().st_mtime_ns == solved
    row = next(
        r for r in pq.read_table(out / "cohort.parquet").to_pylist() if r["trial"] == "S01/walk"
    )
    assert row["gait_velocity_m_s"] == pytest.approx(1.21, abs=0.05)
    assert row["reconstruction_converged"] is True
    # every step finished now: the next run would skip the trial
    spec = next(s for s in discover_cohort(cohort) if s.trial_id == "S01/walk")
    finished = finished_steps(outcome, out / "S01/walk", spec)
    assert set(finished) == {"ik", "analysis", "reconstruction"}


def test_steps_are_checked_by_name(tmp_path, capsys):
    assert [s.name for s in select_steps("reconstruction")] == ["ik", "reconstruction"]
    assert [s.name for s in select_steps(["analysis", "ik"])] == ["ik", "analysis"]
    (tmp_path / "walk.c3d").write_text("")
    argv = ["batch", str(tmp_path), "--out", str(tmp_path / "o"), "--steps", "ik,recon"]
    assert main(argv) == EXIT_BAD_INPUT
    error = capsys.readouterr().err
    assert "--steps" in error and "'recon'" in error and "reconstruction" in error
    assert not (tmp_path / "o").exists()
