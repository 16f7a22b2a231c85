"""Robust inverse kinematics: a displaced marker is dropped and named, noise is not, and DoFs
held at a bound are reported (synthetic walks with known joint angles)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from humoc.errors import InputError
from humoc.mocap import MarkerTrajectories, load_ik_result
from humoc.mocap.ik_robust import (
    RobustLoss,
    RobustSettings,
    bound_warnings,
    droppable,
    fraction_at_bound,
    robust_weights,
)
from humoc.mocap.inverse_kinematics import (
    InverseKinematics,
    ik_position_bounds,
    tight_gait_bounds,
)
from humoc.mocap.synthetic import (
    noisy_markers,
    synthetic_walk,
    write_static_c3d,
    write_walk_c3d,
)
from humoc.model import DofKind
from humoc.workflows.ik import TRC_FILE, IKSettings, ik_folder
from humoc.workflows.output import Reporter

#: A constant displacement of 35 cm (a marker stuck on the wrong place, or two swapped).
DISPLACEMENT_M = 0.35 * np.array([0.15, 0.2, -0.25]) / np.linalg.norm([0.15, 0.2, -0.25])


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk(duration_s=1.5)


@pytest.fixture(scope="module")
def solver(walk):
    return InverseKinematics(walk.model, walk.marker_labels)


def markers_of(walk, positions):
    return MarkerTrajectories(walk.marker_labels, positions, walk.rate_hz, 0.0)


def angle_rms_deg(walk, result) -> float:
    rotations = [k for k, d in enumerate(walk.model.tree.dofs) if d.kind is DofKind.ROTATION]
    error = np.degrees(result.q[:, rotations] - walk.q[:, rotations])
    return float(np.sqrt(np.mean(error**2)))


def test_weights_of_the_losses():
    r = np.array([0.0, 0.03, 0.06, np.nan])
    cauchy = robust_weights(r, RobustSettings(RobustLoss.CAUCHY, scale_m=0.03))
    np.testing.assert_allclose(cauchy, [1.0, 0.5, 0.2, 1.0])
    huber = robust_weights(r, RobustSettings("huber", scale_m=0.03))
    np.testing.assert_allclose(huber, [1.0, 1.0, 0.5, 1.0])
    np.testing.assert_allclose(robust_weights(r, RobustSettings("squared")), 1.0)
    with pytest.raises(InputError, match="unknown loss"):
        RobustSettings("tukey")
    with pytest.raises(InputError, match="scale_m"):
        RobustSettings(scale_m=0.0)


@pytest.mark.parametrize("label", ["RTIB", "LASI", "LTHI"])
def test_displaced_marker_is_dropped_and_the_angles_recovered(walk, solver, label):
    positions = noisy_markers(walk, 0.002, gaps=False, seed=1)
    positions[:, walk.marker_labels.index(label)] += DISPLACEMENT_M
    markers = markers_of(walk, positions)
    plain = solver.solve(markers)
    robust = solver.solve(markers, robust=RobustSettings())
    # least squares bends the body around the bad marker: several degrees RMS, some joints
    # pinned at a bound; the robust fit is as good as with the marker in place (about 1 deg,
    # the ankle roll that two foot markers hardly see)
    assert angle_rms_deg(walk, plain) > 4.0
    assert angle_rms_deg(walk, robust) < 1.2
    assert angle_rms_deg(walk, plain) > 4 * angle_rms_deg(walk, robust)
    assert robust.excluded_markers == (label,)
    (verdict,) = robust.robust.markers
    assert verdict.name == label and verdict.action == "dropped"
    assert 0.30 < verdict.median_residual_m < 0.40 and verdict.fraction_beyond == 1.0
    assert label in verdict.describe() and "cm" in verdict.describe()
    assert robust.robust.passes == 2
    # the dropped marker's residual is kept (about 35 cm), but not in the fit's RMS
    column = robust.marker_names.index(label)
    assert np.nanmedian(robust.residuals_m[:, column]) == pytest.approx(0.35, abs=0.02)
    assert np.nanmean(robust.rms_m) < 0.005 < np.nanmean(plain.rms_m)
    assert robust.bound_warnings() == {}


def test_realistic_noise_is_not_dropped(walk, solver):
    """1 cm per axis of noise on one marker plus a 2 cm soft-tissue sway: kept."""
    positions = noisy_markers(walk, 0.002, gaps=False, seed=2)
    column = walk.marker_labels.index("RTHI")
    rng = np.random.default_rng(5)
    sway = 0.02 * np.sin(2 * np.pi * walk.time_s / 1.1)[:, None] * np.array([1.0, 0.5, 0.0])
    positions[:, column] += sway + rng.normal(0.0, 0.01, (walk.time_s.size, 3))
    markers = markers_of(walk, positions)
    result = solver.solve(markers, robust=RobustSettings())
    assert result.excluded_markers == ()
    assert result.robust.passes == 1
    assert "RTHI" not in result.robust.dropped
    # the noise's own effect on the angles, as in least squares (the loss barely acts)
    assert angle_rms_deg(walk, result) < angle_rms_deg(walk, solver.solve(markers)) + 0.1


def test_clean_trial_is_unchanged_by_the_robust_loss(walk, solver):
    markers = markers_of(walk, noisy_markers(walk, 0.002, gaps=False, seed=3))
    plain = solver.solve(markers)
    robust = solver.solve(markers, robust=RobustSettings())
    assert robust.robust.markers == () and robust.excluded_markers == ()
    # 2 mm noise moves the angles by about 1 deg RMS; the loss changes them by far less
    change = np.degrees(robust.q[:, 3:] - plain.q[:, 3:])
    assert np.sqrt(np.mean(change**2)) < 0.05 and np.abs(change).max() < 0.3


def test_only_marker_of_a_segment_is_kept_and_reported():
    segments = ["pelvis"] * 4 + ["thigh_right", "shank_right", "shank_right"]
    active = np.ones(7, dtype=bool)
    required = ["thigh_right", "shank_right"]
    assert droppable(4, segments, active, "pelvis", required) == "the only marker on thigh_right"
    assert droppable(5, segments, active, "pelvis", required) is None
    assert droppable(0, segments, active, "pelvis", required) is None
    active[1] = False
    assert "only 2" in droppable(0, segments, active, "pelvis", required)


def test_fraction_at_bound_and_warning():
    bounds = np.array([[-1.0, 1.0], [0.0, 2.0], [-np.inf, np.inf]])
    q = np.zeros((10, 3))
    q[:3, 0] = 1.0  # 30 % at the upper bound
    q[:1, 1] = 0.0  # 10 % at the lower bound
    q[1:, 1] = 1.0
    q[4, :] = np.nan  # an unsolved frame does not count
    fractions = fraction_at_bound(q, bounds, ("a", "b", "c"))
    assert fractions == pytest.approx({"a": 3 / 9, "b": 1 / 9})
    assert bound_warnings(fractions) == pytest.approx({"a": 3 / 9})
    assert fraction_at_bound(q, bounds, ("a", "b", "c"), skip=("a",)).keys() == {"b"}


def test_bound_warning_fires_when_the_motion_exceeds_the_gait_range(walk):
    """Knee flexed to 1.5 rad (Table B.1 allows 1.2) in 40 % of the frames: the gait fit
    holds it at the bound there and says so; the anatomical range fits it."""
    model = walk.model
    knee = model.dof_names.index("knee_right_rotY")
    q = walk.q.copy()
    n = q.shape[0]
    flexed = np.arange(n) >= int(0.6 * n)
    q[flexed, knee] = 1.5
    solver = InverseKinematics(model, walk.marker_labels)
    positions = np.stack([solver.kinematics.positions(frame) for frame in q])
    columns = [solver.marker_names.index(label) for label in walk.marker_labels]
    markers = markers_of(walk, positions[:, columns])
    result = solver.solve(markers, robust=RobustSettings())
    warnings = result.bound_warnings()
    assert warnings["knee_right_rotY"] == pytest.approx(flexed.mean(), abs=0.05)
    tight = tight_gait_bounds(result, model)
    assert tight["knee_right_rotY"] == warnings["knee_right_rotY"]
    assert set(tight) <= set(warnings)
    assert ik_position_bounds(model)[knee, 1] == pytest.approx(1.2)
    wide = InverseKinematics(model, walk.marker_labels, joint_range="anatomical")
    refit = wide.solve(markers, robust=RobustSettings())
    assert "knee_right_rotY" not in refit.bound_warnings()
    assert np.abs(refit.q[flexed, knee] - 1.5).max() < 0.02  # the weak neutral pull


def test_ik_step_names_the_dropped_marker(walk, tmp_path, capsys):
    """The ik step of a C3D whose LTIB moved 35 cm after the static trial (scaled from the
    static trial, where it sat right): console and results.json name it."""
    positions = noisy_markers(walk, 0.001, gaps=False)
    positions[:, walk.marker_labels.index("LTIB")] += DISPLACEMENT_M
    path = write_walk_c3d(walk, tmp_path / "walk.c3d", positions_m=positions)
    static = write_static_c3d(walk.model, tmp_path / "static.c3d")
    out = tmp_path / "ik"
    out.mkdir()
    summary = ik_folder(path, out, IKSettings(sex="male"), static=static, reporter=Reporter())
    printed = capsys.readouterr().out
    assert "LTIB dropped: median residual 3" in printed
    stored = json.loads((out / "results.json").read_text())
    assert stored["markers_dropped"] == ["LTIB"] == summary["markers_dropped"]
    (entry,) = stored["robust"]["dropped"]
    assert entry["marker"] == "LTIB" and 0.3 < entry["median_residual_m"] < 0.4
    assert stored["marker_rms_m"] < 0.01
    assert stored["bound_warnings"] == {}
    assert (stored["body"]["sex"], stored["body"]["sex_source"]) == ("male", "given")
    back = load_ik_result(out).result  # what humoc reconstruct reads of the folder
    assert back.excluded_markers == ("LTIB",)
    assert np.nanmean(back.rms_m) == pytest.approx(stored["marker_rms_m"], rel=1e-3)
    # The TRC written for OpenSim's IK holds the fitted markers only, not the dropped one.
    trc_labels = (out / TRC_FILE).read_text().splitlines()[3].split("\t")
    assert "LTIB" not in trc_labels and "RTIB" in trc_labels
