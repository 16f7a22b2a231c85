"""Gait reconstruction (thesis ch. 5): stride events, the stage sequence of Fig. 5.2, the contact
sets, the reference, contact-point fitting, the force-rate term, bad inputs and a failed solve
through the CLI, and one whole reconstruction of the Plug-in-Gait stride against its plates
(about a minute; its timing is measured by ``benchmarks/gait_reconstruction.py``)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from humoc.anthropometry import PROSTHETIC_SHANKS
from humoc.cli.main import EXIT_BAD_INPUT, EXIT_FAILURE, main
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import (
    EventKind,
    GaitEvent,
    Side,
    detect_gait_events,
    fill_gaps,
    load_trial,
    low_pass,
)
from humoc.mocap.ik_files import load_ik_result, write_ik_folder
from humoc.mocap.inverse_kinematics import inverse_kinematics
from humoc.mocap.scaling import scale_model
from humoc.ocp import Continuous, Impact, Ipopt
from humoc.studies.gait_reconstruction import (
    FOOT_CONTACTS,
    GaitReconstruction,
    ReconstructionResult,
    ReconstructionSettings,
    Reference,
    fit_contact_points,
    fit_forefoot_hinges,
    flat_foot_windows,
    grf_validation,
    reconstruction_events,
    still_point,
    stride_events,
)
from humoc.studies.gait_reconstruction.stages import double_supports, trailing_share
from humoc.workflows.reconstruction import (
    ReconstructionStepSettings,
    observed_model_and_q,
    prosthetic_model_and_q,
    reconstruction_folder,
)

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
PIG_MOTION = DATA / "gait_fullbody" / "btk_PiG_Motion-FlatFoot-Full.c3d"
PIG_STATIC = DATA / "gait_fullbody" / "btk_PiG_Calibration-FlatFoot-Full.c3d"

pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"recordings not found at {DATA}")

L, R = Side.LEFT, Side.RIGHT
HS, TO = EventKind.HEEL_STRIKE, EventKind.TOE_OFF


def _event(kind, side, t, source="force_plate"):
    return GaitEvent(kind, side, t, source)


@pytest.fixture(scope="module")
def pig(tmp_path_factory):
    """The Plug-in-Gait walk: trial, scaled model, IK (folder too) and detected events."""
    static = load_trial(PIG_STATIC)
    scaling = scale_model(static, mass_kg=47.5, height_m=1.505, sex="female")
    trial = load_trial(PIG_MOTION)
    ik = inverse_kinematics(scaling.model, low_pass(fill_gaps(trial.markers)))
    folder = tmp_path_factory.mktemp("pig_ik")
    write_ik_folder(folder, ik, scaling.model)
    return {
        "trial": trial,
        "model": scaling.model,
        "ik": ik,
        "folder": folder,
        "events": detect_gait_events(trial),
        "file_events": reconstruction_events(trial),
    }


THESIS = ReconstructionSettings(sequence="thesis", forefoot_contact="sole")


@pytest.fixture(scope="module")
def study(pig):
    """The thesis's formulation: Fig. 5.2 as drawn, the forefoot on its sole points."""
    return GaitReconstruction(
        pig["model"], pig["ik"].time_s, pig["ik"].q, pig["events"], THESIS, source=str(PIG_MOTION)
    )


def test_stride_from_left_toe_off_with_most_plate_events(pig):
    stride = stride_events(pig["events"])
    # plate events: right heel strike 2.551 (before), left heel strike 3.053, right toe off
    # 3.144, left toe off 3.659; the left toe off at 2.653 is kinematic
    assert stride["toe_off_A"].side is L
    assert stride["toe_off_A"].time_s == pytest.approx(2.653, abs=0.01)
    assert stride["heel_strike_A"].time_s == pytest.approx(3.053, abs=1e-6)
    assert stride["toe_off_B"].time_s == pytest.approx(3.144, abs=1e-6)
    assert stride["toe_off_A_end"].time_s == pytest.approx(3.659, abs=1e-6)
    assert stride["heel_strike_B_before"].time_s == pytest.approx(2.551, abs=1e-6)
    # asking for another start picks the stride nearest to it
    assert stride_events(pig["events"], start_s=2.1)["toe_off_A"].side is R


def test_missing_or_out_of_order_events_are_input_errors():
    complete = [
        _event(TO, L, 1.0),
        _event(HS, L, 1.4),
        _event(TO, R, 1.5),
        _event(HS, R, 1.9),
        _event(TO, L, 2.0),
    ]
    assert stride_events(complete)["toe_off_A_end"].time_s == 2.0
    with pytest.raises(InputError, match="no complete stride"):
        stride_events(complete[:-1], source="walk.c3d")
    with pytest.raises(InputError, match="no toe off"):
        stride_events([e for e in complete if e.kind is HS])
    swapped = [*complete[:2], _event(TO, R, 1.3), *complete[3:]]  # toe off before heel strike
    with pytest.raises(InputError, match="out of order") as error:
        stride_events(swapped, source="walk.c3d")
    assert error.value.source == "walk.c3d"


def test_thesis_sequence_of_fig_5_2(study):
    stages = study.stages
    assert len(stages) == 8
    assert sum(s.spec.impact for s in stages) == 4  # 8 phases + 4 impacts = 12 stages
    right, left = R, L  # A = left swings first, B = right stands
    expected = [
        {right: "flat", left: None},
        {right: "forefoot", left: None},
        {right: "forefoot", left: "heel"},
        {right: "forefoot", left: "flat"},
        {right: None, left: "flat"},
        {right: None, left: "forefoot"},
        {right: "heel", left: "forefoot"},
        {right: "flat", left: "forefoot"},
    ]
    assert [dict(s.support) for s in stages] == expected
    assert [s.spec.impact for s in stages] == [False, False, True, True] * 2
    # contact rows: flat 6, forefoot 5, heel 3
    counts = [sum(len(c.axes) for c in s.contacts()) for s in stages]
    assert counts == [6, 5, 8, 11, 6, 5, 8, 11]
    # stages tile the stride; initial durations from the events, bounds around them
    assert stages[0].start_s == pytest.approx(study.events["toe_off_A"].time_s)
    assert stages[-1].end_s == pytest.approx(study.events["toe_off_A_end"].time_s)
    for a, b in zip(stages, stages[1:], strict=False):
        assert a.end_s == pytest.approx(b.start_s)
    for s in stages:
        assert s.lower_s <= s.duration_s <= s.upper_s
    # heel off (right) before the left heel strike, foot flat after it
    times = study.contact_times_s
    assert study.events["toe_off_A"].time_s < times["heel_off_B"] < 3.053
    assert 3.053 < times["foot_flat_A"] < 3.144


def test_hallux_push_off_sequence(pig):
    """hallux-push-off: Fig. 5.2 but stages 6 and 12 with the trailing foot on its hallux
    alone (x y z); Meta5's normal force vanishes at the end of the stage before (the other
    foot's foot flat), and Meta5 is a free point (kept above the floor) through stage 6."""
    study = GaitReconstruction(
        pig["model"],
        pig["ik"].time_s,
        pig["ik"].q,
        pig["events"],
        ReconstructionSettings(sequence="hallux-push-off", forefoot_contact="sole"),
    )
    stages = study.stages
    assert [s.name for s in stages][3::4] == ["B_hallux_A_flat", "A_hallux_B_flat"]
    assert dict(stages[3].support) == {R: "hallux", L: "flat"}
    assert dict(stages[7].support) == {R: "flat", L: "hallux"}
    assert [sum(len(c.axes) for c in s.contacts()) for s in stages] == [6, 5, 8, 9, 6, 5, 8, 9]
    assert [(c.point, c.axes) for c in stages[3].contacts() if c.point.endswith("_right")] == [
        ("hallux_right", ("x", "y", "z"))
    ]
    assert "meta5_right" in stages[3].free_points()
    # the end of stage 3 (right forefoot, left heel): the right Meta5 force is zero there
    rows, lower, upper = study._end_rows(2)
    problem_rows = {c.point for c in stages[2].contacts()} - {c.point for c in stages[3].contacts()}
    assert problem_rows == {"meta5_right"}
    assert len(rows) >= 1 and (lower[0], upper[0]) == (0.0, 0.0)


def test_still_point_recovers_a_hinge():
    """A body turning about a fixed axis through p (along its y) in two windows, placed
    elsewhere in each: the fitted x, z are p's and the places are where p stands; with
    the frames' origins jittered by 1 mm the point moves by under 2 mm."""
    rng = np.random.default_rng(3)
    hinge = np.array([0.15, 0.01, -0.03])
    places = np.array([[0.2, 0.1, 0.02], [1.4, -0.1, 0.02]])
    rotations, origins, windows = [], [], []
    for w, place in enumerate(places):
        for angle in np.linspace(0.0, 0.7, 20):
            yaw = 0.2 * w  # a different heading in each window
            rotation = _rotation_z(yaw) @ _rotation_y(angle) @ _rotation_x(0.1 * angle)
            rotations.append(rotation)
            origins.append(place - rotation @ hinge)
            windows.append(w)
    rotations, origins, windows = np.array(rotations), np.array(origins), np.array(windows)
    x, z, fitted = still_point(rotations, origins, windows, hinge[1])
    assert (x, z) == pytest.approx((hinge[0], hinge[2]), abs=1e-9)
    np.testing.assert_allclose(fitted, places, atol=1e-9)
    jittered = origins + rng.normal(0.0, 0.001, origins.shape)
    x, z, _ = still_point(rotations, jittered, windows, hinge[1])
    assert np.hypot(x - hinge[0], z - hinge[2]) < 0.002


def _rotation_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rotation_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rotation_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_forefoot_on_fitted_hinges(pig):
    """The default forefoot contact: hinge points mtp1 / mtp5 fitted to the IK of each
    foot's forefoot intervals, above the sole and forward of Meta5 on this walk; the
    forefoot stages stand on them (mtp1 x y z, mtp5 x z, the push-off on mtp1 alone); at
    heel off only the heel's force vanishes (the sole points hand their load to the
    hinges); A's mtp1 starts the stride at its flat-foot height."""
    study = GaitReconstruction(pig["model"], pig["ik"].time_s, pig["ik"].q, pig["events"])
    assert study.settings.forefoot_contact == "hinge"
    assert set(study.hinges) == {f"mtp{i}_{s}" for i in (1, 5) for s in ("right", "left")}
    points = {p.name: p.position for p in study.model.tree.contact_points}
    for name, fit in study.hinges.items():
        side = name.rsplit("_", 1)[1]
        sole = points[("hallux_" if name.startswith("mtp1") else "meta5_") + side]
        assert tuple(fit["position_m"]) == points[name]
        assert 0.005 < points[name][2] - sole[2] < 0.06  # above the sole
        assert fit["spread_m"] < 0.01  # the IK keeps it within a centimetre
        assert 0.0 < fit["ground_height_m"] < 0.04
        assert not fit["clipped"]
    stages = study.stages
    assert [(c.point, c.axes) for c in stages[1].contacts()] == [
        ("mtp1_right", ("x", "y", "z")),
        ("mtp5_right", ("x", "z")),
    ]
    assert [c.point for c in stages[3].contacts() if c.point.endswith("_right")] == ["mtp1_right"]
    assert {"hallux_right", "meta5_right", "heel_right"} <= set(stages[1].free_points())
    rows, lower, upper = study._end_rows(0)  # B's heel off: heel z force, then the window
    assert len(rows) == 2 and (lower[0], upper[0]) == (0.0, 0.0)
    transcription = study.problem.transcribe()
    block = next(b for b in transcription.constraint_blocks if b.name.endswith("start/toe_off"))
    height = study.hinges["mtp1_left"]["ground_height_m"]
    assert block.lower == pytest.approx([height]) and block.upper == pytest.approx([height])
    with pytest.raises(InputError, match="forefoot contact"):
        GaitReconstruction(
            pig["model"],
            pig["ik"].time_s,
            pig["ik"].q,
            pig["events"],
            ReconstructionSettings(forefoot_contact="toes"),
        )


def test_hinge_without_ik_frames_is_the_sole_point(pig):
    """A foot whose forefoot intervals hold no IK frame keeps its hinges at the sole points
    (no fit, spread NaN); the other foot is fitted."""
    t = pig["ik"].time_s
    windows = {R: [(t[-1] + 1.0, t[-1] + 2.0)], L: [(3.3, 3.6)]}
    flat = {R: (2.7, 2.9), L: (3.1, 3.2)}
    model, report = fit_forefoot_hinges(pig["model"], pig["ik"].q, t, windows, flat)
    points = {p.name: p.position for p in model.tree.contact_points}
    assert points["mtp1_right"] == points["hallux_right"]
    assert points["mtp5_right"] == points["meta5_right"]
    assert np.isnan(report["mtp1_right"]["spread_m"]) and report["mtp1_right"]["frames"] == 0
    assert report["mtp1_left"]["frames"] > 10 and report["mtp1_left"]["spread_m"] < 0.02


def test_centre_of_pressure_of_a_force_above_the_floor(study):
    """A force (f_x, 0, f_z) at a point h above the floor crosses the floor at
    x - h f_x / f_z; on the floor the centre of pressure is the point itself."""
    functions = study.functions
    q = study.ik_q[study.ik_q.shape[0] // 2].copy()
    heel = functions.point_position(q, "heel_right")
    phase = SimpleNamespace(
        q=np.column_stack([q, q]),
        contact_axes=(("heel_right", "x"), ("heel_right", "z")),
        contact_forces=np.array([[30.0, 0.0], [300.0, 300.0]]),
    )
    result = ReconstructionResult.__new__(ReconstructionResult)
    result.study = study
    result.solution = SimpleNamespace(phases=[phase])
    cop = result.foot_centre_of_pressure_m()[R]
    assert cop[0, 0] == pytest.approx(heel[0] - heel[2] * 30.0 / 300.0, abs=1e-12)
    assert cop[1, :2] == pytest.approx(heel[:2], abs=1e-12)
    assert (cop[:, 2] == 0.0).all()
    assert np.isnan(result.foot_centre_of_pressure_m()[L]).all()


def test_flat_sequence_and_constraints(pig):
    flat = GaitReconstruction(
        pig["model"],
        pig["ik"].time_s,
        pig["ik"].q,
        pig["events"],
        ReconstructionSettings(sequence="flat"),
    )
    assert [s.name for s in flat.stages] == [
        "B_flat",
        "double_A_front",
        "A_flat",
        "double_B_front",
    ]
    assert [s.spec.impact for s in flat.stages] == [False, True, False, True]
    constraints = flat.problem.constraints
    # at each phase end: released contacts, touch-down and approach of the next impact's
    # points, and the event window (or, last, the stride duration)
    transcription = flat.problem.transcribe()
    sizes = {b.name: b.lower.size for b in transcription.constraint_blocks}
    flat_points = 3  # heel, hallux, meta5
    assert sizes["constraint/B_flat/end"] == 2 * flat_points + 1  # A's foot lands flat
    assert sizes["constraint/double_A_front/end"] == flat_points + 1  # B's toe off
    assert sizes["constraint/double_B_front/end"] == flat_points + 1  # A's toe off, duration
    block = next(
        b for b in transcription.constraint_blocks if b.name == "constraint/double_B_front/end"
    )
    recorded = flat.events["toe_off_A_end"].time_s - flat.start_s
    assert block.lower[-1] == block.upper[-1] == pytest.approx(recorded)
    assert "start/toe_off" in constraints and "A_flat/clearance" in constraints
    # no torque on the six pelvis DoFs: the model's actuated DoFs exclude them
    assert not set(range(6)) & set(flat.functions.actuated)
    with pytest.raises(InputError, match="sequence"):
        GaitReconstruction(
            pig["model"],
            pig["ik"].time_s,
            pig["ik"].q,
            pig["events"],
            ReconstructionSettings(sequence="spiral"),
        )


def test_contact_sets_are_non_redundant(study):
    """The contact Jacobian of every stage has full row rank at a recorded pose, and the
    forefoot set stops the foot turning about the hallux (Meta5 x, since the hallux point
    lies at the first metatarsal head, beside Meta5)."""
    functions = study.functions
    q = study.ik_q[study.ik_q.shape[0] // 2]
    for stage in study.stages:
        axes = tuple((c.point, a) for c in stage.contacts() for a in c.axes)
        jacobian = np.asarray(functions.axis_rows(axes)(q, np.zeros_like(q))[1])
        singular = np.linalg.svd(jacobian, compute_uv=False)
        assert jacobian.shape[0] == len(axes)
        assert singular.min() > 1e-3 * singular.max(), stage.name
    forefoot = dict(study.stages[1].forefoot_sets)["forefoot"]
    assert forefoot == (("hallux", "xyz"), ("meta5", "xz"))
    # the unmoved toe-tip hallux needs Meta5 y instead (the thesis's geometry)
    assert FOOT_CONTACTS["forefoot"] == (("hallux", "xyz"), ("meta5", "yz"))


def test_reference_fits_ik_and_evaluates_in_casadi(study):
    reference = study.reference
    t = study.ik_time_s
    inside = (t >= reference.start_s) & (t <= reference.end_s)
    error = reference(t[inside]) - study.ik_q[inside]
    rotations = [i for i, d in enumerate(study.model.tree.dofs) if d.kind == "rotation"]
    assert np.degrees(np.sqrt(np.mean(error[:, rotations] ** 2))) < 0.3
    symbol = ca.SX.sym("t")
    function = ca.Function("ref", [symbol], [reference(symbol)])
    assert np.allclose(np.asarray(function(3.1)).ravel(), reference(3.1).ravel(), atol=1e-12)
    # a linear trend alone is reproduced exactly
    times = np.linspace(0.0, 1.0, 51)
    line = np.column_stack([2.0 * times + 1.0, -times])
    fitted = Reference.fit(times, line, 0.0, 1.0, terms=6)
    assert np.allclose(fitted(times), line, atol=1e-10)


def test_contact_points_fitted_to_the_floor(pig):
    windows = flat_foot_windows(stride_events(pig["events"]))
    model, shifts = fit_contact_points(pig["model"], pig["ik"].q, pig["ik"].time_s, windows)
    functions = ModelFunctions(model)
    t = pig["ik"].time_s
    positions = np.asarray(functions.marker_positions.map(t.size)(pig["ik"].q.T))
    positions = positions.reshape(3, t.size, -1)
    for name in shifts:
        side = R if name.endswith("right") else L
        inside = (t >= windows[side][0]) & (t <= windows[side][1])
        z = positions[2, inside, functions.point_index(name)]
        assert abs(np.median(z)) < 1e-3, name
    # the unfitted model's hallux lies centimetres below the floor in mid stance
    assert shifts["hallux_right"] > 0.02


@pytest.mark.slow
def test_failed_solve_is_reported_and_saved(pig, tmp_path):
    """Two IPOPT iterations: exit status 1, the last iterate and the outputs marked."""
    out = tmp_path / "recon"
    status = main(
        [
            "reconstruct",
            str(PIG_MOTION),
            "--ik",
            str(pig["folder"]),
            "--sequence",
            "flat",
            "--max-iterations",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert status == EXIT_FAILURE
    results = json.loads((out / "results.json").read_text())
    assert results["converged"] is False
    assert results["solver_status"] == "Maximum_Iterations_Exceeded"
    assert results["iterations"] == 2
    solution = json.loads((out / "solution.json").read_text())
    assert solution["success"] is False and len(solution["phases"]) == 4
    for name in ("reconstruction.mot", "reconstruction.sto", "grf_validation.csv"):
        assert (out / name).is_file()


def test_bad_inputs_through_the_cli(pig, tmp_path, capsys):
    status = main(
        [
            "reconstruct",
            str(PIG_MOTION),
            "--ik",
            str(pig["folder"]),
            "--start",
            "2.6",
            "--strides",
            "5",
            "--out",
            str(tmp_path / "many"),
        ]
    )
    assert status == EXIT_BAD_INPUT
    assert "strides" in capsys.readouterr().err


@pytest.mark.slow
def test_trc_walk_with_its_forces_through_the_cli(tmp_path):
    """A TRC walk and the ground-reaction MOT recorded with it (the Rajagopal walk, no subject
    data in the files: 75 kg, 1.80 m given): the plates time the stride and are there to
    validate against; two iterations, so the run reports a solver failure (exit 1) with all
    files written. Without ``--forces`` the validation says the trial has no plates."""
    folder = DATA / "gait_trc_mot"
    common = [
        "reconstruct",
        str(folder / "osm_rajagopal_motion_capture_walk.trc"),
        "--static",
        str(folder / "osm_rajagopal_static_walk_1.trc"),
        "--mass",
        "75",
        "--height",
        "1.8",
        "--sex",
        "female",
        "--max-iterations",
        "2",
        "--quiet",
    ]
    out = tmp_path / "with_forces"
    forces = ["--forces", str(folder / "osm_rajagopal_grf_walk.mot")]
    assert main([*common, *forces, "--out", str(out)]) == EXIT_FAILURE
    results = json.loads((out / "results.json").read_text())
    assert results["converged"] is False
    sources = {e["source"] for e in results["stride_events"].values()}
    assert "force_plate" in sources
    assert results["grf_validation"]["available"] is True
    assert set(results["grf_validation"]["vertical_r"]) == {"right", "left"}
    assert (out / "grf_validation.csv").is_file()
    bare = tmp_path / "without"
    assert main([*common, "--ik", str(out / "ik"), "--out", str(bare)]) == EXIT_FAILURE
    validation = json.loads((bare / "results.json").read_text())["grf_validation"]
    assert validation == {"available": False, "reason": "the trial has no force plates"}


def test_validation_without_plates_says_why():
    # a trial without plates: the validation is skipped, saying why, before any result is read
    validation = grf_validation(None, ())
    assert validation == {"available": False, "reason": "the trial has no force plates"}


def test_optional_marker_and_force_terms(pig):
    trial = pig["trial"]
    study = GaitReconstruction(
        pig["model"],
        pig["ik"].time_s,
        pig["ik"].q,
        pig["events"],
        ReconstructionSettings(marker_weight=1.0, grf_weight=1.0),
        markers=low_pass(fill_gaps(trial.markers)),
        plates=trial.force_plates,
    )
    names = set(study.problem.objectives)
    assert {f"markers/{s.name}" for s in study.stages} <= names
    assert len(study.tracked_markers) >= 30
    # the right foot's plate (FP1, 2.551-3.144 s) carries its four stances of the stride's
    # first half, none of its second (the right heel strike at 3.5 s is off the plates)
    right = sorted(n.split("/")[1] for n in names if n.startswith("grf_right/"))
    assert right == sorted(s.name for s in study.stages[:4])
    # the left foot's (FP2, 3.054-3.650 s) every stance stage: each stage's frames lie within
    left = sorted(n.split("/")[1] for n in names if n.startswith("grf_left/"))
    assert left == sorted(s.name for s in study.stages[2:])
    # off by default
    plain = set(
        GaitReconstruction(
            pig["model"], pig["ik"].time_s, pig["ik"].q, pig["events"]
        ).problem.objectives
    )
    stages = study.stages
    force_rates = {f"force_rate/{s.name}" for s in stages} | {
        f"force_rate/{a.name}->{b.name}" for a, b in zip(stages, stages[1:], strict=False)
    }
    assert plain == {f"fit/{s.name}" for s in stages} | force_rates


def test_reconstruction_events_take_the_files_where_kinematics_would(pig):
    """Plate events stay; the kinematic ones are replaced by the file's (Vicon's) events."""
    events = pig["file_events"]
    sources = {(e.kind, e.side, round(e.time_s, 3)): e.source for e in events}
    assert sources[(HS, L, 3.053)] == "force_plate"
    assert sources[(TO, R, 3.144)] == "force_plate"
    assert sources[(TO, L, 3.659)] == "force_plate"
    # the kinematic right heel strike (3.496 s) becomes the file's 3.57 s, the left toe off
    # starting the stride (2.653 s) the file's 2.65 s
    assert sources[(HS, R, 3.57)] == "file"
    assert sources[(TO, L, 2.65)] == "file"
    assert len(events) == len(pig["events"])
    assert not any(e.source == "kinematics" for e in events if 2.5 < e.time_s < 3.7)


def test_force_rate_term_is_the_integrated_squared_foot_force_rate(study):
    """The force-rate terms, declared in the problem, at the initial guess against the same
    sum in numpy: within each phase sum_k |dF/BW|^2 / h, and at each phase switch the jump of
    each foot's force; each weighted by the setting, under its own name."""
    transcription = study.problem.transcribe()
    nlp = transcription.nlp
    values = ca.Function("terms", [nlp["x"]], list(transcription.objective_terms.values()))(
        nlp["x0"]
    )
    got = dict(
        zip(transcription.objective_terms, (np.asarray(v).item() for v in values), strict=True)
    )
    body_weight = 9.81 * study.model.tree.total_mass_kg
    weight = study.settings.force_rate_regularisation
    assert weight == pytest.approx(0.1)
    rates = [k for k in study.problem.objectives if k.startswith("force_rate/")]
    assert rates and all(study.problem.objectives[k].weight == weight for k in rates)

    def feet(v, column):
        forces = transcription.block(f"{v.phase.name}/contact_forces").initial[:, column]
        total = np.zeros(6)
        for row, (point, axis) in enumerate(v.phase.contact_axes):
            total[(0 if point.endswith("_right") else 3) + "xyz".index(axis)] += forces[row]
        return total / body_weight

    previous = None
    for v in transcription.phases:
        h = v.phase.initial_duration / v.phase.intervals
        inside = sum(
            np.sum((feet(v, k + 1) - feet(v, k)) ** 2) / h for k in range(v.phase.intervals)
        )
        assert got[f"force_rate/{v.phase.name}"] == pytest.approx(inside, rel=1e-9)
        if previous is not None:
            jump = np.sum((feet(v, 0) - feet(previous, -1)) ** 2) / h
            name = f"force_rate/{previous.phase.name}->{v.phase.name}"
            assert got[name] == pytest.approx(jump, rel=1e-9)
        previous = v
    total = sum(v for k, v in got.items() if k.startswith("force_rate/"))
    objective = np.asarray(ca.Function("f", [nlp["x"]], [nlp["f"]])(nlp["x0"])).item()
    fit = sum(v for k, v in got.items() if k.startswith("fit/"))
    assert total > 0
    assert objective == pytest.approx(fit + weight * total, rel=1e-9)


def test_implied_ground_force_rows_of_the_fit_terms(study, pig):
    """The IK-implied ground force, stacked into each phase's fit term: at the initial guess
    each fit term exceeds the same study's without it (com_force_weight 0) by the weight
    squared times sum_k |(sum of the forces - m (a_com(t_k) + g)) / BW|^2 over its nodes."""
    assert study.settings.com_force_weight == pytest.approx(0.7)
    without = GaitReconstruction(
        pig["model"],
        pig["ik"].time_s,
        pig["ik"].q,
        pig["events"],
        dataclasses.replace(THESIS, com_force_weight=0.0),
    )

    def fit_values(s):
        transcription = s.problem.transcribe()
        nlp = transcription.nlp
        names = [k for k in transcription.objective_terms if k.startswith("fit/")]
        terms = [transcription.objective_terms[k] for k in names]
        values = ca.Function("fits", [nlp["x"]], terms)(nlp["x0"])
        return transcription, dict(zip(names, (float(v) for v in values), strict=True))

    transcription, with_term = fit_values(study)
    _, plain = fit_values(without)
    mass = study.model.tree.total_mass_kg
    body_weight = 9.81 * mass
    (reference,) = study.com_references
    start = 0.0
    for v in transcription.phases:
        forces = transcription.block(f"{v.phase.name}/contact_forces").initial
        times = start + np.linspace(0.0, v.phase.initial_duration, v.phase.intervals + 1)
        start = times[-1]
        sums = np.zeros((3, forces.shape[1]))
        for row, (_, axis) in enumerate(v.phase.contact_axes):
            sums["xyz".index(axis)] += forces[row]
        wanted = mass * (reference.acceleration(times + study.start_s).T + [[0], [0], [9.81]])
        implied = np.sum(((sums - wanted) / body_weight) ** 2)
        name = f"fit/{v.phase.name}"
        assert implied > 0
        assert with_term[name] - plain[name] == pytest.approx(0.49 * implied, rel=1e-7)


def _solutions_agree(a, b, rtol):
    assert a.status == b.status and a.iterations == b.iterations
    assert a.objective == pytest.approx(b.objective, rel=rtol)
    for p, q in zip(a.phases, b.phases, strict=True):
        assert p.duration == pytest.approx(q.duration, rel=rtol)
        scale = max(1.0, np.abs(q.q).max())
        assert np.abs(p.q - q.q).max() <= rtol * scale
        forces = max(1.0, np.abs(q.contact_forces).max()) if q.contact_forces.size else 1.0
        assert np.abs(p.contact_forces - q.contact_forces).max() <= rtol * forces


def test_the_study_solves_its_problem_as_declared(study):
    """``study.solve`` adds nothing to ``study.problem``: five IPOPT iterations of each from
    the same start reach the same iterate (the force-rate terms included)."""
    solver = Ipopt(max_iterations=5)
    by_problem = study.problem.solve(solver, formulation=study.settings.formulation)
    by_study = study.solve(solver).solution
    assert by_study.iterations == 5
    assert any(k.startswith("force_rate/") for k in by_study.objective_terms)
    _solutions_agree(by_problem, by_study, 1e-9)


@pytest.mark.slow
def test_problem_solve_and_study_solve_give_the_same_solution(pig):
    """The flat sequence on a 40 ms grid solved to convergence both ways: objective and
    solution equal to the solver's tolerance."""
    study = GaitReconstruction.from_trial(
        pig["trial"],
        load_ik_result(pig["folder"]),
        ReconstructionSettings(sequence="flat", node_spacing_s=0.04),
    )
    by_study = study.solve()
    by_problem = study.problem.solve(Ipopt(max_iterations=500), formulation="implicit")
    assert by_study.converged
    _solutions_agree(by_problem, by_study.solution, 1e-6)


def _solved_within_the_targets(study, plates, joint_rms_deg=2.0):
    """Solve ``study`` (no plate force in its objective) and check the targets of a recorded
    stride: converged, joint RMS <= ``joint_rms_deg`` against the IK, defects <= 1e-6,
    unilateral forces, an unactuated pelvis, and per foot vertical r >= 0.9 and RMSE <= 10 %
    body weight."""
    assert not any(name.startswith("grf_") for name in study.problem.objectives)
    result = study.solve()
    summary = result.summary()
    assert result.converged
    assert summary["joint_rms_deg"] <= joint_rms_deg
    assert summary["max_defect"] <= 1e-6
    assert summary["min_vertical_contact_force_n"] >= -1e-3
    assert summary["pelvis_residual_max"] <= 1e-6
    validation = grf_validation(result, plates)
    for side in ("right", "left"):
        assert validation["vertical_r"][side] >= 0.9
        assert validation["vertical_rmse_bw"][side] <= 0.10
    return result


@pytest.mark.slow
@pytest.mark.parametrize(
    "settings",
    [ReconstructionSettings(grf_weight=0.0), dataclasses.replace(THESIS, grf_weight=0.0)],
    ids=["default", "thesis"],
)
def test_plug_in_gait_stride_against_its_plates(pig, settings):
    """The whole stride (8 phases, 4 impacts) with the plates' force not in the objective,
    by default (hinged forefoot, hallux push-off) and as the thesis draws it (sole points):
    converged, within 2 deg of IK (measured 1.00 / 1.21 deg), defects under 1e-6, unilateral
    forces, and the vertical force of each foot where its plate carries it within r >= 0.9
    (measured 0.96 / 0.94 both) and RMSE <= 10 % body weight (measured 9.2 / 9.1 % and
    9.2 / 9.4 %)."""
    trial = pig["trial"]
    study = GaitReconstruction(
        pig["model"],
        pig["ik"].time_s,
        pig["ik"].q,
        pig["file_events"],
        settings,
        plates=trial.force_plates,
    )
    result = _solved_within_the_targets(study, trial.force_plates)
    # the switches stay at the plates' events within their 5 ms
    events = {e.kind.value + "_" + str(e.side): e.time_s for e in result.reconstructed_events()}
    assert events["toe_off_right"] == pytest.approx(3.144, abs=0.0051)
    assert events["heel_strike_left"] == pytest.approx(3.053, abs=0.0051)


RCH_MOTION = DATA / "gait_multistride" / "c3dparser_RCH.08.c3d"
RCH_STATIC = DATA / "gait_multistride" / "c3dparser_RCH.01_static.c3d"


@pytest.fixture(scope="module")
def rch():
    """The multi-stride walk (5 plates, lower body and trunk markers): IK and events."""
    static = load_trial(RCH_STATIC)
    trial = load_trial(RCH_MOTION)
    scaling = scale_model(static, mass_kg=trial.mass_kg, height_m=trial.height_m, sex="female")
    ik = inverse_kinematics(scaling.model, low_pass(fill_gaps(trial.markers)))
    model, q, rigid = observed_model_and_q(scaling.model, ik.q, ik.locked_dofs)
    return {
        "trial": trial,
        "model": model,
        "ik": dataclasses.replace(ik, q=q, dof_names=model.dof_names),
        "rigid": rigid,
        "events": reconstruction_events(trial),
    }


def test_lower_body_recording_reconstructs_with_rigid_arms_and_head(rch, tmp_path):
    """No marker of the multi-stride walk sees the arms or the head: their joints are made
    rigid (thesis §5.1); an IK folder written by ``humoc ik`` gives the same through
    ``load_ik_result``'s ``locked_dofs``."""
    arms = {"shoulder_right", "shoulder_left", "elbow_right", "elbow_left"}
    assert arms <= set(rch["rigid"]) <= arms | {"head"}  # the head sees MAN here
    dofs = {"shoulder": 3, "elbow": 1, "head": 3}
    expected = 34 - sum(dofs[j.split("_")[0]] for j in rch["rigid"])
    assert rch["model"].nq == expected
    assert not any(n.startswith(tuple(rch["rigid"])) for n in rch["model"].dof_names)
    assert rch["ik"].q.shape == (rch["ik"].time_s.size, expected)
    # through a folder: results.json names the held DoFs
    full = scale_model(load_trial(RCH_STATIC), mass_kg=48.8, height_m=1.629, sex="female").model
    folder = tmp_path / "ik"
    ik = inverse_kinematics(full, low_pass(fill_gaps(rch["trial"].markers)))
    write_ik_folder(folder, ik, full)
    (folder / "results.json").write_text(json.dumps({"locked_dofs": list(ik.locked_dofs)}))
    loaded = load_ik_result(folder)
    assert set(loaded.result.locked_dofs) == set(ik.locked_dofs)
    assert observed_model_and_q(loaded.model, loaded.result.q, loaded.result.locked_dofs)[2]


def test_two_strides_are_one_problem(rch):
    """strides=2: the 8 stages of each stride in turn, the second's named ``_2``; the first
    stride's last stage continues into the second's first at A's toe off (no impact, A's
    forefoot forces zero there, the switch within the toe off's window); the stride duration
    is the two strides' recorded one; too many strides is an input error naming them."""
    study = GaitReconstruction(
        rch["model"], rch["ik"].time_s, rch["ik"].q, rch["events"], strides=2
    )
    first, second = study.stride_event_sets
    assert second["toe_off_A"] is first["toe_off_A_end"]
    assert [s.stride for s in study.stages] == [0] * 8 + [1] * 8
    assert [s.name for s in study.stages[8:]] == [f"{s.name}_2" for s in study.stages[:8]]
    assert not study.stages[8].spec.impact
    names = [p.name for p in study.problem.phases]
    assert names[7:9] == ["A_hallux_B_flat", "B_flat_2"]
    assert isinstance(study.problem.transitions[7], Continuous)
    assert isinstance(study.problem.transitions[2], Impact)
    rows, lower, upper = study._end_rows(7)
    a = first["toe_off_A"].side
    window = first["toe_off_A_end"].time_s - study.start_s
    tolerance = {"force_plate": 0.005, "file": 0.03}.get(first["toe_off_A_end"].source, 0.05)
    assert (lower[-1], upper[-1]) == pytest.approx((window - tolerance, window + tolerance))
    forefoot_rows = [c for c in study.stages[7].contacts() if c.point.endswith(f"_{a}")]
    assert len(rows) == len(forefoot_rows) + 1  # A's vertical forces vanish, and the window
    _, low, high = study._end_rows(15)
    assert low[-1] == high[-1] == pytest.approx(study.end_s - study.start_s)
    assert study.end_s == second["toe_off_A_end"].time_s
    assert study.reference.coefficients.shape[0] == 80
    # each stride's stages track a reference of that stride's window, with 40 cosines
    assert [r.coefficients.shape[0] for r in study.stride_references] == [40, 40]
    for (a, b), events in zip(study.stride_windows_s, (first, second), strict=True):
        assert (a + 0.05, b - 0.05) == pytest.approx(
            (events["toe_off_A"].time_s, events["toe_off_A_end"].time_s)
        )
    assert {st.stride for st in study.stages} == {0, 1}
    with pytest.raises(InputError, match="complete stride") as error:
        GaitReconstruction(rch["model"], rch["ik"].time_s, rch["ik"].q, rch["events"], strides=3)
    assert error.value.field == "strides"


@pytest.mark.slow
def test_multistride_walk_within_the_targets(rch):
    """A stride of the multi-stride walk (lower-body markers, 48.8 kg, arms and head rigid)
    with the default settings: converged, defects under 1e-6, unilateral forces, the joint
    angles within 2 deg RMS of the IK (measured 1.49 deg; 2.85 deg with the thesis's sole
    points and sequence), and the vertical forces against the plates within r >= 0.9 and
    RMSE <= 10 % body weight (measured r 0.96 / 0.97, 7.5 / 8.6 %)."""
    trial = rch["trial"]
    study = GaitReconstruction(
        rch["model"],
        rch["ik"].time_s,
        rch["ik"].q,
        rch["events"],
        start_s=6.543,
        plates=trial.force_plates,
    )
    _solved_within_the_targets(study, trial.force_plates, joint_rms_deg=2.0)


@pytest.mark.slow
def test_prosthetic_variant_of_the_scaled_subject(pig, tmp_path):
    """§5.1's prosthetic model (Table 5.3 shank on the left, head and shoulders rigid, elbows
    free: 25 DoFs) built from the scaled Plug-in-Gait subject, through the workflow's folder path
    on the default 20 ms grid with the plates' force not in the objective: converged (measured
    38 iterations), defects under 1e-6, no pelvis actuation, unilateral forces, joint RMS 1.23
    deg, vertical force r 0.96 / 0.95 and RMSE 9.3 / 8.2 % body weight (right / left), within
    the 10 % of the other recorded strides. On a 40 ms grid the right foot reached 10.4 %, and
    the unmodified model on that grid 10.0 %: the grid, not the prosthesis, moved it."""
    shank = PROSTHETIC_SHANKS["transfem-gen1"]
    model, q = prosthetic_model_and_q(
        pig["model"], pig["ik"].q, "transfem-gen1", "left", elbows_free=True
    )
    assert model.nq == 25 and q.shape == (pig["ik"].q.shape[0], 25)
    assert "elbow_left_rotY" in model.dof_names and "head_rotY" not in model.dof_names
    left = model.tree.segment("shank_left")
    assert left.mass_kg == shank.mass_kg
    assert left.com == (0.0, 0.0, -shank.com_m)
    assert left.inertia == pytest.approx(shank.inertia_kgm2)
    assert model.tree.segment("shank_right") == pig["model"].tree.segment("shank_right")
    column = pig["model"].dof_names.index("knee_left_rotY")
    np.testing.assert_array_equal(
        q[:, model.dof_names.index("knee_left_rotY")], pig["ik"].q[:, column]
    )

    out = tmp_path / "prosthetic"
    out.mkdir()
    results = reconstruction_folder(
        PIG_MOTION,
        pig["folder"],
        out,
        ReconstructionStepSettings(
            problem=ReconstructionSettings(grf_weight=0.0),
            prosthesis="transfem-gen1",
            elbows_free=True,
        ),
    )
    assert results["converged"]
    assert results["model_dofs"] == 25
    assert len(results["joint_rms_by_dof_deg"]) == 25 - 3  # the rotations
    assert results["max_defect"] <= 1e-6
    assert results["pelvis_residual_max"] <= 1e-6
    assert results["min_vertical_contact_force_n"] >= -1e-3
    assert results["joint_rms_deg"] <= 2.0
    validation = results["grf_validation"]
    # the body weight is the prosthetic model's: the table's shank replaces the subject's
    scaled_mass = pig["model"].tree.total_mass_kg
    expected = scaled_mass - pig["model"].tree.segment("shank_left").mass_kg + shank.mass_kg
    assert validation["body_weight_n"] == pytest.approx(9.81 * expected, rel=1e-9)
    assert expected < scaled_mass - 0.3
    for foot in ("right", "left"):
        assert validation["vertical_r"][foot] >= 0.9
        assert validation["vertical_rmse_bw"][foot] <= 0.10


def test_unknown_prosthesis_is_an_input_error(pig, tmp_path, capsys):
    status = main(
        [
            "reconstruct",
            str(PIG_MOTION),
            "--ik",
            str(pig["folder"]),
            "--prosthesis",
            "wooden-leg",
            "--out",
            str(tmp_path / "bad"),
        ]
    )
    assert status == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--prosthesis" in err and "wooden-leg" in err
    assert all(name in err for name in PROSTHETIC_SHANKS)


SHARE = ReconstructionSettings(double_support_share_weight=1.0, double_support_node_spacing_s=0.01)


@pytest.fixture(scope="module")
def shared(pig):
    """The default formulation with the smooth-transition prior and a 10 ms double-support
    grid."""
    return GaitReconstruction(pig["model"], pig["ik"].time_s, pig["ik"].q, pig["events"], SHARE)


def test_double_supports_of_the_stride(shared):
    """Two double supports, each the leading foot's heel strike to the trailing foot's toe
    off of the events (the right foot trails first: the stride starts at the left toe off),
    each with ``round(duration / 10 ms)`` intervals, the single supports at 20 ms."""
    events = shared.events
    supports = double_supports(shared.stages)
    assert [(d.trailing, d.leading) for d in supports] == [(R, L), (L, R)]
    assert [d.stages for d in supports] == [(2, 3), (6, 7)]
    assert supports[0].start_s == pytest.approx(events["heel_strike_A"].time_s)
    assert supports[0].end_s == pytest.approx(events["toe_off_B"].time_s)
    assert supports[1].start_s == pytest.approx(events["heel_strike_B"].time_s)
    assert supports[1].end_s == pytest.approx(events["toe_off_A_end"].time_s)
    for index, stage in enumerate(shared.stages):
        spacing = 0.01 if index in (2, 3, 6, 7) else 0.02
        assert stage.intervals == max(2, round(stage.duration_s / spacing))


def test_share_term_is_the_smooth_transition_residual(shared):
    """The prior's terms at the initial guess against numpy: at every node of a double
    support (F_trail - s(tau) (F_trail + F_lead))^2 / BW^2, tau from the node's time over
    the support's span, weighted by the setting; and the gradient of the terms (the
    durations included, through tau) against central differences along a random
    direction."""
    transcription = shared.problem.transcribe()
    nlp = transcription.nlp
    names = [k for k in transcription.objective_terms if k.startswith("share/")]
    assert names == [f"share/{shared.stages[i].name}" for i in (2, 3, 6, 7)]
    assert all(shared.problem.objectives[k].weight == 1.0 for k in names)
    terms = ca.Function("terms", [nlp["x"]], [transcription.objective_terms[k] for k in names])
    got = [np.asarray(v).item() for v in terms(nlp["x0"])]
    body_weight = 9.81 * shared.model.tree.total_mass_kg
    phases = {v.phase.name: v for v in transcription.phases}
    clock = shared.start_s
    starts = {}
    for stage in shared.stages:
        starts[stage.name] = clock
        clock += stage.duration_s
    expected = []
    for support in double_supports(shared.stages):
        for index in support.stages:
            name = shared.stages[index].name
            v = phases[name]
            forces = transcription.block(f"{name}/contact_forces").initial
            t = starts[name] + np.linspace(0, v.phase.initial_duration, v.phase.n_nodes)
            vertical = {
                side: sum(
                    forces[row]
                    for row, (point, axis) in enumerate(v.phase.contact_axes)
                    if axis == "z" and point.endswith(f"_{side}")
                )
                for side in (R, L)
            }
            share = trailing_share((t - support.start_s) / (support.end_s - support.start_s))
            trailing, leading = vertical[support.trailing], vertical[support.leading]
            residual = (trailing - share * (trailing + leading)) / body_weight
            expected.append(float(np.sum(residual**2)))
    assert got == pytest.approx(expected, rel=1e-9)
    assert sum(got) > 1e-3
    total = ca.sum1(ca.vertcat(*[transcription.objective_terms[k] for k in names]))
    gradient = ca.Function("g", [nlp["x"]], [ca.gradient(total, nlp["x"])])
    value = ca.Function("v", [nlp["x"]], [total])
    x0 = np.asarray(nlp["x0"]).ravel()
    direction = np.random.default_rng(5).normal(size=x0.size)
    h = 1e-6 * np.linalg.norm(x0) / np.linalg.norm(direction)
    numeric = (float(value(x0 + h * direction)) - float(value(x0 - h * direction))) / (2 * h)
    analytic = float(np.asarray(gradient(x0)).ravel() @ direction)
    assert numeric == pytest.approx(analytic, rel=1e-5)


def _vertical_split_cost(study, stage, fraction):
    """The smallest horizontal contact force [N] that, with the motion fixed, moves 1 N of
    vertical load from the left foot to the right: over the null space of the pelvis rows'
    contact-force columns (forces that change no unactuated equation), at the reference
    posture ``fraction`` into ``stage``."""
    functions = study.functions
    axes = tuple((c.point, a) for c in stage.contacts() for a in c.axes)
    t = stage.start_s + fraction * stage.duration_s
    q = np.asarray(study.reference(np.array([t]))).ravel()
    jacobian = np.asarray(functions.axis_rows(axes)(q, np.zeros(functions.nq))[1])
    unactuated = [i for i in range(functions.nq) if i not in set(functions.actuated)]
    _, values, vt = np.linalg.svd(jacobian.T[unactuated, :])
    null = vt[np.sum(values > 1e-9 * values[0]) :].T  # (n_axes, k)
    right = np.array([a == "z" and p.endswith("_right") for p, a in axes], dtype=float)
    horizontal = np.array([a != "z" for p, a in axes])
    split = right @ null  # vertical load on the right per unit of each null direction
    h = null[horizontal]
    coefficients = np.linalg.lstsq(h.T @ h + 1e-12 * np.eye(h.shape[1]), split, rcond=None)[0]
    coefficients /= split @ coefficients
    moved = null @ coefficients
    left = np.array([a == "z" and p.endswith("_left") for p, a in axes], dtype=float)
    assert right @ moved == pytest.approx(1.0) and left @ moved == pytest.approx(-1.0)
    return float(np.linalg.norm(moved[horizontal]))


def test_double_support_split_is_set_by_statics_in_the_heel_stages(pig):
    """Where the leading foot stands on its heel point and the trailing foot on its hinges,
    the whole-body equations leave the vertical split free only against internal horizontal
    forces over 20 times its size (the moment balance sets it); once the leading foot is
    flat, its centre of pressure slides and the split is free (no horizontal force)."""
    study = GaitReconstruction(pig["model"], pig["ik"].time_s, pig["ik"].q, pig["events"])
    names = [s.name for s in study.stages]
    for name, low, high in (
        ("B_forefoot_A_heel", 20.0, 100.0),
        ("A_forefoot_B_heel", 20.0, 100.0),
        ("B_hallux_A_flat", 0.0, 1e-6),
        ("A_hallux_B_flat", 0.0, 1e-6),
    ):
        stage = study.stages[names.index(name)]
        for fraction in (0.1, 0.5, 0.9):
            assert low <= _vertical_split_cost(study, stage, fraction) <= high


@pytest.mark.parametrize(
    "field, value",
    [
        ("double_support_share_weight", -1.0),
        ("double_support_share_decay", 0.0),
        ("double_support_node_spacing_s", 0.0),
        ("double_support_force_rate", "both"),
    ],
)
def test_bad_double_support_settings_are_input_errors(field, value):
    with pytest.raises(InputError) as error:
        ReconstructionSettings(**{field: value})
    assert error.value.field == field.replace("_", " ")
