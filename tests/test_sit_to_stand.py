"""Optimal sit-to-stand (thesis Chapter 6): constraints, physics and the thesis's findings."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from humoc.anthropometry import preset
from humoc.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from humoc.errors import InputError
from humoc.mocap import load_ik_result
from humoc.model import build_sts_model
from humoc.studies import StudyResult
from humoc.studies import sit_to_stand_files as files
from humoc.studies.sit_to_stand import (
    BODY_JOINTS,
    CHAIR_FRICTION,
    POWER_SMOOTHING_W,
    THESIS_DURATION_BOUNDS_S,
    THESIS_TABLE_6_2,
    ProblemVariant,
    SitToStand,
    SitToStandSettings,
    chair_of_height,
    default_chair,
    sitting_pose_on,
)
from humoc.studies.sit_to_stand.problem import _smooth_abs as smooth_abs
from humoc.studies.sit_to_stand_recording import recorded_rises


@pytest.fixture(scope="module")
def model():
    return build_sts_model(preset("elderly-male-p50"))


@pytest.fixture(scope="module")
def solved(model):
    return {level: SitToStand(model, level).solve() for level in ("high-dynamic", "unimpaired")}


@pytest.fixture(scope="module")
def assisted(model):
    return SitToStand(model, "severely-impaired").solve()


def body_indices(result):
    return [result.dof_names.index(f"{j}_rotY") for j in BODY_JOINTS]


def test_default_chair_puts_thighs_horizontal_and_knees_above_toes(model):
    study = SitToStand(model, "unimpaired")
    f = study.functions
    pose = sitting_pose_on(f, default_chair(f))
    assert pose[0] + pose[1] == pytest.approx(-math.pi / 2, abs=1e-9)  # thigh horizontal
    assert np.sum(pose[:3]) == pytest.approx(0.0, abs=1e-9)  # pelvis upright
    knee = np.asarray(f.point_position(pose, "support_knee")).ravel()
    toe = np.asarray(f.point_position(pose, "toe")).ravel()
    assert knee[0] == pytest.approx(toe[0], abs=1e-9)


def test_chair_of_height_round_trips_and_refuses_unreachable_seats(model):
    f = SitToStand(model, "unimpaired").functions
    chair = chair_of_height(f, 0.36)
    pose = sitting_pose_on(f, chair)
    seat = np.asarray(f.point_position(pose, "chair_contact")).ravel()
    assert seat[2] == pytest.approx(0.36, abs=1e-9)
    assert pose[0] + pose[1] == pytest.approx(-math.pi / 2, abs=1e-9)
    with pytest.raises(InputError, match="seat height"):
        chair_of_height(f, 0.9)


def test_smooth_power_underestimates_the_absolute_value_by_less_than_eps():
    p = np.linspace(-500.0, 500.0, 2001)
    smooth = np.array([float(smooth_abs(v)) for v in p])
    assert np.all(smooth <= np.abs(p) + 1e-12)
    assert np.all(np.abs(p) - smooth < POWER_SMOOTHING_W)
    large = np.abs(p) > 4 * POWER_SMOOTHING_W
    assert np.all((np.abs(p) - smooth)[large] / np.abs(p)[large] < 0.25)


@pytest.mark.parametrize("level", ["high-dynamic", "unimpaired"])
def test_unassisted_rise_starts_seated_and_ends_upright_at_rest(solved, model, level):
    result = solved[level]
    assert result.converged and result.solution.max_constraint_violation < 1e-6
    prep, transfer = result.solution.phases
    assert np.allclose(prep.q[:, 0], result.study.sitting_pose, atol=1e-8)
    assert np.allclose(prep.qdot[:, 0], 0.0, atol=1e-8)
    assert np.allclose(transfer.q[:, -1], 0.0, atol=1e-8)
    assert np.allclose(transfer.qdot[:, -1], 0.0, atol=1e-8)
    bounds = np.array([d.torque_bounds[1] for d in model.tree.dofs])
    assert np.all(np.abs(result.stacked("tau")) <= bounds[:, None] + 1e-6)


@pytest.mark.parametrize("level", ["high-dynamic", "unimpaired"])
def test_chair_force_is_unilateral_within_friction_and_vanishes_at_lift_off(solved, level):
    chair = solved[level].chair_force_n()
    assert np.all(chair[1] >= -1e-6)
    assert np.all(np.abs(chair[0]) <= CHAIR_FRICTION * chair[1] + 1e-6)
    assert chair[1, -1] == pytest.approx(0.0, abs=1e-6)
    # seated, the chair carries a good part of the body weight
    weight = solved[level].study.body_weight_n
    assert chair[1, 0] > 0.3 * weight


@pytest.mark.parametrize("level", ["high-dynamic", "unimpaired"])
def test_every_interval_resimulates_to_its_next_node(solved, level):
    """The grid resolves the dynamics: an accurate integrator started at each node with the
    solution's torques and chair forces reaches the next node within a few milliradians (an
    exploited discretisation misses by tenths of a radian)."""
    errors = solved[level].interval_errors()
    assert max(e.max() for e in errors.values()) < 5e-3


def test_high_dynamic_rises_faster_and_uses_the_arms_more(solved):
    """§6.3: the weaker power weight gives a faster transfer with more arm motion and less
    knee torque."""
    fast, calm = solved["high-dynamic"], solved["unimpaired"]
    assert fast.phase_durations_s["transfer"] < calm.phase_durations_s["transfer"]
    assert sum(fast.phase_durations_s.values()) < sum(calm.phase_durations_s.values())

    def arm_travel(result):
        names = result.dof_names
        arms = [names.index("shoulder_rotY"), names.index("elbow_rotY")]
        return np.ptp(result.stacked("q")[arms], axis=1).sum()

    assert arm_travel(fast) > arm_travel(calm)
    assert fast.peak_torques_nm()["knee_rotY"] < calm.peak_torques_nm()["knee_rotY"]


def test_assisted_forces_and_arm_posture_hold_at_every_node(assisted):
    assert assisted.converged
    weight = assisted.study.body_weight_n
    forces = assisted.support_forces_n()
    tol = 1e-5
    assert np.all(forces["support_mid_trunk"][1] <= 0.5 * weight + tol)
    assert np.all(forces["support_knee"][0] >= -50 - tol)
    assert np.all(forces["support_knee"][0] <= tol)
    assert np.all(np.abs(forces["support_knee"][1]) <= 5 + tol)
    assert np.all(forces["support_forearm"][1] <= 100 + tol)
    points = assisted.point_trajectories_m(("shoulder", "elbow", "wrist"))
    forearm = points["wrist"] - points["elbow"]
    angle = np.degrees(np.arctan2(forearm[1], forearm[0]))
    assert np.all((angle > 12 - 1e-3) & (angle < 15 + 1e-3))
    assert np.all(points["wrist"][1] <= points["shoulder"][1] + 1e-6)
    # the drag carries weight: the support is used
    assert np.max(forces["support_mid_trunk"][1]) > 0.25 * weight


def test_assisted_rise_has_a_short_preparation_and_ends_upright(assisted, solved):
    """§6.4.1: the assisted subject builds up little momentum; the preparation is short."""
    prep = assisted.phase_durations_s["preparation"]
    assert prep < min(r.phase_durations_s["preparation"] for r in solved.values())
    transfer = assisted.solution.phase("transfer")
    body = body_indices(assisted)
    assert np.allclose(transfer.q[body, -1], 0.0, atol=1e-8)
    assert np.allclose(transfer.qdot[:, -1], 0.0, atol=1e-8)
    assert max(e.max() for e in assisted.interval_errors().values()) < 5e-3


def test_requirements_file_round_trips_and_rejects_foreign_files(assisted, tmp_path):
    path = files.write_requirements(assisted, tmp_path / "requirements.json")
    data = files.read_requirements(path)
    nodes = sum(len(p["time_s"]) for p in data["phases"])
    assert nodes == assisted.time_s().size
    knee = np.array(data["support_points"]["support_knee"]["position_m"])
    # the knee starts above the toes and ends above the ankle (§6.4.1)
    assert knee[-1, 0] == pytest.approx(0.0, abs=1e-6)
    assert knee[0, 0] > 0.15
    bad = tmp_path / "other.json"
    bad.write_text(json.dumps({"format": "something", "version": 1}))
    with pytest.raises(InputError, match="other.json"):
        files.read_requirements(bad)


def test_unassisted_results_have_no_requirements(solved):
    with pytest.raises(InputError, match="assisted"):
        files.requirements(solved["unimpaired"])


def test_cli_writes_the_case_files_and_results(tmp_path, capsys):
    out = tmp_path / "sts"
    code = main(
        ["sts", "--level", "unimpaired", "--subject", "elderly-female-p50", "--out", str(out)]
    )
    assert code == EXIT_OK
    printed = capsys.readouterr().out
    assert "iteration    0" in printed and "violation" in printed  # live solver progress
    results = json.loads((out / "results.json").read_text())
    assert results["converged"] is True
    assert results["max_interval_error_rad"] < 5e-3
    assert set(results["phase_durations_s"]) == {"preparation", "transfer"}
    assert results["peak_torques_nm"]["knee_rotY"] > 50
    for name in ("motion.csv", "sts.mot", "solution.json", "sequence.png", "joint_angles.svg"):
        assert (out / "unimpaired" / name).is_file()
    header = (out / "unimpaired" / "motion.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["time_s", "phase", "ankle_deg"]


def test_cli_refuses_an_unreachable_seat(tmp_path, capsys):
    code = main(["sts", "--seat-height", "1.5", "--out", str(tmp_path / "x")])
    assert code == EXIT_BAD_INPUT
    assert "seat height" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()  # no folder left that looks like a result


SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap" / "sit_to_stand"


@pytest.fixture(scope="module")
def recorded_ik(tmp_path_factory):
    if not SHARED.is_dir():
        pytest.skip(f"the sit-to-stand recording is not at {SHARED}")
    out = tmp_path_factory.mktemp("ik") / "sts"
    code = main(
        [
            "ik",
            str(SHARED / "nimble_Subject4_STS1.trc"),
            "--static",
            str(SHARED / "nimble_Subject4_static1.trc"),
            "--mass",
            "62.6",
            "--height",
            "1.68",
            "--sex",
            "female",
            "--range",
            "anatomical",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == EXIT_OK
    return out


def test_recorded_rises_are_found_in_the_real_trial(recorded_ik):
    """The recording holds five sit-to-stand repetitions of about a second each."""
    rises = recorded_rises(load_ik_result(recorded_ik).result)
    assert len(rises) == 5
    durations = np.array([r.duration_s for r in rises])
    assert np.all((durations > 0.7) & (durations < 1.6))
    for rise in rises:
        assert 70 < rise.start_deg["knee_flexion"] < 120  # seated
        assert rise.ranges_deg["hip_flexion"] > 60


def test_cli_compares_a_prediction_with_the_recording(recorded_ik, tmp_path):
    out = tmp_path / "compare"
    code = main(["sts", "--compare", str(recorded_ik), "--out", str(out), "--quiet"])
    assert code == EXIT_OK
    results = json.loads((out / "results.json").read_text())
    rows = {r["quantity"]: r for r in results["recording_comparison"]["rows"]}
    assert results["recording_comparison"]["rises"] == 5
    # seated like the subject, the predicted hip and knee ranges are those of a real rise
    assert abs(rows["hip_flexion_range_deg"]["difference"]) < 20
    assert abs(rows["knee_flexion_range_deg"]["difference"]) < 20
    assert (out / "recording_comparison.csv").is_file()


def test_results_share_the_study_shape(solved, model):
    """The result is a StudyResult: its typed solve summary is the solution's, and to_dict()
    is its summary ready for JSON; options are checked where they enter."""
    result = solved["unimpaired"]
    assert isinstance(result, StudyResult)
    summary = result.solve_summary
    assert summary.converged and summary.solver_status == result.solution.status
    assert summary.iterations == result.solution.iterations
    assert summary.objective == result.solution.objective
    data = json.loads(json.dumps(result.to_dict()))
    assert data.keys() == result.summary().keys()
    assert data["formulation"] == "implicit"
    with pytest.raises(InputError, match="formulation"):
        SitToStandSettings(formulation="backward_euler")
    with pytest.raises(InputError, match="mobility level"):
        SitToStand(model, "sprinting")


# --- the thesis's problem, Table 6.2 and the smoothing bound ----------------------------------


def test_smooth_power_shortfall_is_the_stated_relative_bound():
    """The module docstring's figures: sqrt(p^2 + eps^2) - eps falls short of |p| = x eps by
    (1 + x - sqrt(1 + x^2)) / x, 22 % at 4 eps, under 10 % beyond 10 eps, under 2.5 % beyond
    39.5 eps and not before 39.4 eps."""
    eps = POWER_SMOOTHING_W
    p = np.linspace(eps / 10, 100 * eps, 20001)
    smooth = np.array([float(smooth_abs(v)) for v in p])
    shortfall = (p - smooth) / p
    x = p / eps
    assert np.allclose(shortfall, (1 + x - np.sqrt(1 + x**2)) / x, atol=1e-12)
    assert np.all(np.diff(shortfall) < 0)  # the relative shortfall only shrinks
    assert float(np.interp(4.0, x, shortfall)) == pytest.approx(0.219, abs=1e-3)
    assert np.all(shortfall[x >= 10.0] < 0.10)
    assert np.all(shortfall[x >= 39.5] < 0.025)
    assert np.all(shortfall[x <= 39.4] > 0.025)


def test_default_problem_durations_against_table_6_2(solved, assisted):
    """The default problem against Table 6.2 (docs/sit-to-stand.md): the assisted rise within
    15 % of the thesis in each phase; the unassisted rises 20-35 % short of the thesis's totals
    (measured 27 % and 30 %: their preparations are 0.4 s where the thesis has 0.9-1.1 s, which
    no element of the problem changes, see the docs)."""
    thesis_phases = THESIS_TABLE_6_2["severely-impaired"]
    for phase, thesis in zip(("preparation", "transfer"), thesis_phases, strict=True):
        assert assisted.phase_durations_s[phase] == pytest.approx(thesis, rel=0.15)
    for level in ("high-dynamic", "unimpaired"):
        total = sum(solved[level].phase_durations_s.values())
        assert 0.65 < total / sum(THESIS_TABLE_6_2[level]) < 0.80
        assert solved[level].phase_durations_s["preparation"] < 0.5 * THESIS_TABLE_6_2[level][0]


def _fixed_transfer(model, level, duration_s):
    settings = SitToStandSettings.for_problem(
        ProblemVariant.THESIS, intervals=(30, round(duration_s / 0.02))
    )
    study = SitToStand(model, level, settings=settings)
    phases = study.problem.phases
    phases[1] = dataclasses.replace(phases[1], duration=duration_s)
    return study.solve()


@pytest.mark.slow
def test_thesis_problem_has_no_finite_transfer_duration(model):
    """(6.2a) as written charges nothing for standing still and less for a slower rise: with
    the transfer fixed, its optimum falls from 1 s to 2 s, and left free the transfer runs to
    the upper bound of its duration (so Table 6.2's 0.78 s cannot be its optimum); the
    preparation stays near 0.4 s, not the thesis's 1.09 s."""
    study = SitToStand(model, "unimpaired", settings=SitToStandSettings.for_problem("thesis"))
    assert "duration" not in study.problem.objectives
    free = study.solve()
    assert free.converged
    low, high = THESIS_DURATION_BOUNDS_S
    assert free.phase_durations_s["transfer"] == pytest.approx(high, abs=1e-3)
    assert 0.3 < free.phase_durations_s["preparation"] < 0.5
    assert max(e.max() for e in free.interval_errors().values()) < 5e-3  # resolved
    one, two = (_fixed_transfer(model, "unimpaired", d) for d in (1.0, 2.0))
    assert one.converged and two.converged
    assert two.solution.objective < one.solution.objective
    assert free.summary()["problem"] == "thesis"


def test_thesis_settings_keep_given_changes_and_reject_unknown_problems():
    settings = SitToStandSettings.for_problem("thesis", intervals=(10, 20))
    assert settings.intervals == (10, 20)
    assert settings.duration_bounds_s == THESIS_DURATION_BOUNDS_S
    assert SitToStandSettings.for_problem("default") == SitToStandSettings()
    with pytest.raises(InputError, match="problem.*nonsense"):
        SitToStandSettings.for_problem("nonsense")


def test_cli_solves_the_thesis_problem_on_request(tmp_path):
    out = tmp_path / "thesis"
    code = main(
        ["sts", "--level", "severely-impaired", "--problem", "thesis", "--intervals", "20", "30"]
        + ["--out", str(out)]
    )
    assert code == EXIT_OK
    case = json.loads((out / "results.json").read_text())["cases"][0]
    assert case["problem"] == "thesis" and case["intervals"] == [20, 30]
    assert case["duration_bounds_s"] == list(THESIS_DURATION_BOUNDS_S)
    assert case["weights"]["duration"] == 0.0 and "duration" not in case["objective_terms"]
