"""Scaling and inverse kinematics on the shared recordings; ``humoc ik`` and its output folder."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from humoc.anthropometry import Subject
from humoc.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import MarkerTrajectories, fill_gaps, load_trial, low_pass
from humoc.mocap.ik_files import load_ik_result
from humoc.mocap.inverse_kinematics import (
    ik_position_bounds,
    inverse_kinematics,
    lower_body_weights,
)
from humoc.mocap.scaling import scale_model
from humoc.model import build_gait_model

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
PIG_MOTION = DATA / "gait_fullbody" / "btk_PiG_Motion-FlatFoot-Full.c3d"
PIG_STATIC = DATA / "gait_fullbody" / "btk_PiG_Calibration-FlatFoot-Full.c3d"

#: Any gait model: lower_body_weights needs only its marker names and segments.
TEMPLATE = build_gait_model(Subject("female", 1.7, 60.0))

pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"recordings not found at {DATA}")

#: (static, motion, subject values the files lack, joint range): every marker recording in
#: the shared folder. The Rajagopal files store no subject: 75 kg, 1.80 m are assumed (the
#: lengths come from the markers; the mass only sets segment masses).
LOWER_BODY_CASES = {
    "rch": (
        "gait_multistride/c3dparser_RCH.01_static.c3d",
        "gait_multistride/c3dparser_RCH.08.c3d",
        {},
        "gait",
    ),
    "functional": (
        "gait_multistride/btk_FunctionalStatic.c3d",
        "gait_multistride/btk_FunctionalWalk.c3d",
        {},
        "gait",
    ),
    "rajagopal": (
        "gait_trc_mot/osm_rajagopal_static_walk_1.trc",
        "gait_trc_mot/osm_rajagopal_motion_capture_walk.trc",
        {"mass_kg": 75.0, "height_m": 1.80},
        "gait",
    ),
    "sit_to_stand": (
        "sit_to_stand/nimble_Subject4_static1.trc",
        "sit_to_stand/nimble_Subject4_STS1.trc",
        {"mass_kg": 62.6, "height_m": 1.68},
        "anatomical",
    ),
}


def prepared(trial):
    return low_pass(fill_gaps(trial.markers))


@pytest.fixture(scope="module")
def pig_scaling():
    return scale_model(load_trial(PIG_STATIC), sex="female")


@pytest.fixture(scope="module")
def pig_result(pig_scaling):
    return inverse_kinematics(pig_scaling.model, prepared(load_trial(PIG_MOTION)))


def test_scaling_reads_the_subject_and_widths_from_the_plug_in_gait_files(pig_scaling):
    model = pig_scaling.model
    assert model.subject.mass_kg == pytest.approx(47.5)
    assert model.subject.height_m == pytest.approx(1.505)
    widths = pig_scaling.measurements
    assert widths.source == "file"
    assert widths.knee_width_m["left"] == pytest.approx(0.105)
    assert widths.ankle_width_m["right"] == pytest.approx(0.055)
    # thigh and shank from the joint centres: close to de Leva's for a 1.505 m woman and
    # together about the file's leg length (800 mm ASIS to malleolus) less the ASIS height
    # above the hip centre and the ankle centre above the malleolus
    for side in ("right", "left"):
        thigh = pig_scaling.segment_lengths[f"thigh_{side}"]
        shank = pig_scaling.segment_lengths[f"shank_{side}"]
        assert 0.36 < thigh < 0.45 and 0.34 < shank < 0.43
        assert 0.72 < thigh + shank < 0.84
        assert model.tree.segment(f"shank_{side}").joint_position[2] == pytest.approx(-thigh)
    assert np.nanmean(pig_scaling.static_fit.rms_m) < 0.01
    assert model.tree.total_mass_kg == pytest.approx(47.5, rel=1e-3)


def test_plug_in_gait_walk_fits_within_two_centimetres(pig_result):
    """Measured: mean residual 1.3 cm, per-frame RMS 1.8 cm (thesis Tables 5.1/5.2: 2.0 cm)."""
    assert pig_result.n_frames == 315
    assert pig_result.mean_residual_m <= 0.02
    assert np.nanmean(pig_result.rms_m) < 0.025
    stats = pig_result.marker_statistics()
    lower = [n for n in stats if n[1:] in ("ASI", "PSI", "KNE", "ANK", "HEE", "TOE")]
    assert max(stats[n]["mean_m"] for n in lower) < 0.02


def test_plug_in_gait_angles_are_continuous_within_range_and_gait_like(pig_scaling, pig_result):
    q = pig_result.q
    assert np.isfinite(q).all()
    bounds = ik_position_bounds(pig_scaling.model)
    assert np.all(q >= bounds[:, 0] - 1e-9) and np.all(q <= bounds[:, 1] + 1e-9)
    rotations = [k for k, n in enumerate(pig_result.dof_names) if "rot" in n]
    # the largest change between frames 10 ms apart: 4.4 deg measured; 8 deg stated bound
    assert np.degrees(np.abs(np.diff(q[:, rotations], axis=0))).max() < 8.0
    for side in ("right", "left"):
        knee = np.degrees(pig_result.angle(f"knee_{side}_rotY"))
        assert 45.0 < knee.max() < 80.0  # swing-phase knee flexion of walking
        assert knee.min() < 15.0  # near extension at heel strike
        hip = np.degrees(pig_result.angle(f"hip_{side}_rotY"))  # + is extension
        assert hip.max() - hip.min() > 30.0
    walked = q[-1, 0] - q[0, 0]
    duration = pig_result.time_s[-1] - pig_result.time_s[0]
    assert 1.0 < walked / duration < 1.3  # the MANIFEST's 1.16 m/s


@pytest.mark.parametrize("case", sorted(LOWER_BODY_CASES))
def test_every_recording_scales_and_tracks_a_window(case):
    static_file, motion_file, subject, joint_range = LOWER_BODY_CASES[case]
    static = load_trial(DATA / static_file)
    motion = load_trial(DATA / motion_file)
    scaling = scale_model(static, **subject, sex="female", weights=lower_body_weights(TEMPLATE))
    model = scaling.model
    weights = lower_body_weights(model)
    markers = prepared(motion)
    start = markers.n_frames // 2
    result = inverse_kinematics(
        model, markers, frames=slice(start, start + 50), weights=weights, joint_range=joint_range
    )
    # measured mean residuals: RCH 0.70 cm, FunctionalWalk 0.63 cm, Rajagopal 1.33 cm, STS
    # 0.86 cm; each held to about 1.5 times its own
    bound = {"rch": 0.010, "functional": 0.010, "rajagopal": 0.020, "sit_to_stand": 0.012}
    assert result.mean_residual_m < bound.get(case, 0.02)
    assert np.isfinite(result.q).all()
    assert "elbow_left_rotY" in result.locked_dofs
    assert not any(d.startswith(("hip", "knee", "ankle")) for d in result.locked_dofs)
    assert len(result.marker_names) >= 16
    assert np.degrees(np.abs(np.diff(result.q[:, 3:], axis=0))).max() < 10.0
    if case == "sit_to_stand":
        # the window is mid-rise: the hips flexed past Table B.1's 0.8 rad at some point
        assert np.degrees(-result.angle("hip_right_rotY")).max() > 20.0


def test_missing_mass_and_missing_pelvis_markers_are_input_errors(pig_scaling):
    static = load_trial(DATA / LOWER_BODY_CASES["rajagopal"][0])
    with pytest.raises(InputError, match="mass") as error:
        scale_model(static, sex="female")
    assert "osm_rajagopal_static_walk_1.trc" in str(error.value)
    motion = load_trial(PIG_MOTION)
    keep = [k for k, label in enumerate(motion.markers.labels) if label[1:] not in ("ASI", "PSI")]
    stripped = dataclasses.replace(
        motion,
        markers=MarkerTrajectories(
            tuple(motion.markers.labels[k] for k in keep),
            motion.markers.positions_m[:, keep],
            motion.markers.rate_hz,
            motion.markers.first_time_s,
        ),
    )
    with pytest.raises(InputError, match="pelvis marker") as error:
        inverse_kinematics(pig_scaling.model, stripped)
    assert "btk_PiG_Motion-FlatFoot-Full.c3d" in str(error.value)


def test_cli_writes_the_ik_folder_and_load_ik_result_reads_it_back(tmp_path, capsys, pig_scaling):
    out = tmp_path / "ik"
    code = main(
        [
            "ik",
            str(PIG_MOTION),
            "--static",
            str(PIG_STATIC),
            "--frames",
            "100:160",
            "--sex",
            "female",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == EXIT_OK
    printed = capsys.readouterr().out
    assert "frames/s" in printed
    for name in (
        "ik.mot",
        "ik_residuals.csv",
        "ik_marker_residuals.sto",
        "events.csv",
        "model.bioMod",
        "model.json",
        "results.json",
    ):
        assert (out / name).is_file(), name
    results = json.loads((out / "results.json").read_text())
    assert results["frames"] == 60
    assert results["marker_rms_m"] < 0.025
    assert results["frames_per_second"] > 0
    assert results["frame_conversion"]["length_unit"] == "mm"
    assert results["model"]["n_dof"] == 34
    assert results["scaling"]["measurements"]["source"] == "file"
    # the file's events are matched: every force-plate event within 20 ms of one
    plate_events = [e for e in results["events"] if e["source"] == "force_plate"]
    assert plate_events and all(abs(e["difference_s"]) < 0.02 for e in plate_events)
    residual_rows = (out / "ik_residuals.csv").read_text().splitlines()
    assert residual_rows[0] == "marker,mean_m,sd_m,max_m,present"
    assert residual_rows[-1].startswith("all,")

    loaded = load_ik_result(out)
    assert loaded.result.q.shape == (60, 34)
    assert loaded.result.dof_names == loaded.model.dof_names
    assert loaded.result.mean_residual_m == pytest.approx(results["marker_mean_residual_m"])
    knee = loaded.result.angle("knee_right_rotY")
    mot = (out / "ik.mot").read_text().splitlines()
    header = mot[6].split("\t")
    first = [float(v) for v in mot[7].split("\t")]
    assert np.degrees(knee[0]) == pytest.approx(first[header.index("knee_right_rotY")])
    # the model read back places its markers where the written one did
    q = loaded.result.q[30]
    original = ModelFunctions(pig_scaling.model)  # what the command scaled, built again
    again = ModelFunctions(loaded.model)
    before = np.asarray(original.marker_positions(q))
    assert np.allclose(before, np.asarray(again.marker_positions(q)), atol=1e-9)


def test_cli_bad_input_is_one_line_and_exit_two(tmp_path, capsys):
    static = DATA / LOWER_BODY_CASES["rajagopal"][0]
    motion = DATA / LOWER_BODY_CASES["rajagopal"][1]
    code = main(
        [
            "ik",
            str(motion),
            "--static",
            str(static),
            "--sex",
            "female",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert "mass" in lines[0] and "--mass" in lines[0]
    code = main(["ik", str(tmp_path / "none.c3d"), "--out", str(tmp_path / "p")])
    assert code == EXIT_BAD_INPUT
    assert "none.c3d" in capsys.readouterr().err


def test_ik_position_bounds_free_the_pelvis_and_keep_table_b1(pig_scaling):
    bounds = ik_position_bounds(pig_scaling.model)
    assert np.isinf(bounds[0]).all()
    knee = pig_scaling.model.dof_names.index("knee_left_rotY")
    assert tuple(bounds[knee]) == (0.03, 1.2)
    wide = ik_position_bounds(pig_scaling.model, "anatomical")
    assert wide[knee, 1] > 2.0
