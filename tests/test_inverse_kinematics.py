"""Inverse kinematics on synthetic trials: derivatives, recovery of known angles, bounds, gaps."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from humoc.anthropometry import Subject
from humoc.errors import InputError
from humoc.mocap import MarkerTrajectories
from humoc.mocap.inverse_kinematics import (
    InverseKinematics,
    JointRange,
    MarkerKinematics,
    absent_marker_weights,
    ik_position_bounds,
    inverse_kinematics,
)
from humoc.model import PLUG_IN_GAIT_FULL_BODY, Marker, build_gait_model

RATE_HZ = 100.0


@pytest.fixture(scope="module")
def subject_model():
    return build_gait_model(Subject("female", 1.505, 47.5))


def with_clusters(model):
    """The model plus a three-marker cluster (8-10 cm triangle) on every moving segment, as a
    cluster marker set would have: every DoF is then well observed."""
    extra = []
    for segment in model.tree.segments:
        if not segment.dofs and segment.name.startswith("hand"):
            continue
        z = -0.15 if segment.parent is not None and "trunk" not in segment.name else 0.12
        if segment.name.startswith("foot"):
            corners = ((0.02, 0.06, -0.04), (0.16, -0.06, -0.04), (0.08, 0.0, 0.07))
        else:
            corners = ((0.09, 0.0, z), (0.0, 0.09, z + 0.05), (-0.06, -0.06, z - 0.05))
        extra += [
            Marker(f"{segment.name}_c{k}", segment.name, corner, "cluster")
            for k, corner in enumerate(corners)
        ]
    tree = dataclasses.replace(model.tree, markers=model.tree.markers + tuple(extra))
    return dataclasses.replace(model, tree=tree), [m.name for m in extra]


def smooth_trajectory(model, n_frames, bounds):
    """Every joint DoF moving sinusoidally over 70 % of its range; the pelvis walking +x."""
    time_s = np.arange(n_frames) / RATE_HZ
    low, high = bounds[:, 0].copy(), bounds[:, 1].copy()
    low[:6], high[:6] = (-0.2, -0.1, 0.8, -0.2, -0.15, -0.3), (0.2, 0.1, 0.9, 0.1, 0.15, 0.3)
    middle, half = 0.5 * (low + high), 0.35 * (high - low)
    phases = np.linspace(0.0, 2.0 * np.pi, model.nq, endpoint=False)
    q = middle + half * np.sin(2.0 * np.pi * 0.9 * time_s[:, None] + phases)
    q[:, 0] = 1.2 * time_s - 1.0
    return q


def synthetic_markers(kinematics, q, noise_m, rng):
    positions = np.stack([kinematics.positions(frame) for frame in q])
    positions = positions + rng.normal(0.0, noise_m, positions.shape)
    return MarkerTrajectories(kinematics.marker_names, positions, RATE_HZ, 0.0)


def test_marker_jacobian_matches_central_differences(subject_model):
    kinematics = MarkerKinematics(subject_model, PLUG_IN_GAIT_FULL_BODY)
    rng = np.random.default_rng(3)
    bounds = ik_position_bounds(subject_model)
    q = smooth_trajectory(subject_model, 50, bounds)[17] + 0.05 * rng.standard_normal(34)
    _, jacobian = kinematics.evaluate(q)
    step = 1e-6
    numeric = np.empty_like(jacobian)
    for k in range(subject_model.nq):
        dq = np.zeros(subject_model.nq)
        dq[k] = step
        plus = kinematics.positions(q + dq).ravel()
        minus = kinematics.positions(q - dq).ravel()
        numeric[:, k] = (plus - minus) / (2 * step)
    # central-difference truncation ~ step^2 * |p'''| ~ 1e-12, rounding ~ 1e-16 / step
    assert np.abs(jacobian - numeric).max() < 1e-8
    assert np.abs(jacobian).max() > 0.5  # a pelvis translation moves every marker by 1 m/m


def test_compiled_normal_equations_match_the_virtual_machine(subject_model):
    names = PLUG_IN_GAIT_FULL_BODY[23:39]  # the legs: a smaller function compiles faster
    plain = MarkerKinematics(subject_model, names)
    compiled = MarkerKinematics(subject_model, names, compile=True)
    if not compiled.compiled:
        pytest.skip("no C compiler for CasADi's just-in-time compilation")
    rng = np.random.default_rng(4)
    q = smooth_trajectory(subject_model, 10, ik_position_bounds(subject_model))[3]
    target = plain.positions(q).ravel() + 0.01 * rng.standard_normal(3 * len(names))
    sqrt_w = rng.random(3 * len(names))
    for a, b in zip(
        plain.normal_equations(q, target, sqrt_w),
        compiled.normal_equations(q, target, sqrt_w),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def test_noise_free_markers_give_back_the_angles_exactly(subject_model):
    model, cluster = with_clusters(subject_model)
    names = [*PLUG_IN_GAIT_FULL_BODY, *cluster]
    kinematics = MarkerKinematics(model, names)
    q = smooth_trajectory(model, 60, ik_position_bounds(model))
    markers = synthetic_markers(kinematics, q, 0.0, np.random.default_rng(0))
    result = InverseKinematics(model, names).solve(
        markers, tolerance=1e-12, smoothing_m_per_rad=0.0, neutral_weight_m_per_rad=0.0
    )
    assert np.degrees(np.abs(result.q[:, 3:] - q[:, 3:])).max() < 0.01
    assert np.abs(result.q[:, :3] - q[:, :3]).max() < 1e-5
    assert result.rms_m.max() < 1e-6


def test_two_millimetre_noise_recovers_the_angles_within_one_degree(subject_model):
    """2 mm Gaussian noise on every marker: joint-angle RMS error 0.54 deg over all DoFs and
    frames, at most 0.88 deg for one DoF (the foot's roll), largest single error 2.2 deg."""
    model, cluster = with_clusters(subject_model)
    names = [*PLUG_IN_GAIT_FULL_BODY, *cluster]
    kinematics = MarkerKinematics(model, names)
    q = smooth_trajectory(model, 150, ik_position_bounds(model))
    markers = synthetic_markers(kinematics, q, 0.002, np.random.default_rng(1))
    result = InverseKinematics(model, names).solve(markers)
    error_deg = np.degrees(result.q[:, 3:] - q[:, 3:])
    rms = np.sqrt(np.mean(error_deg**2))
    assert rms < 1.0
    assert np.sqrt(np.mean(error_deg**2, axis=0)).max() < 1.0  # every DoF's RMS
    assert np.abs(error_deg).max() < 3.0
    # the fit reaches the noise: residual RMS of 3-D noise with sigma 2 mm is ~3.5 mm
    assert 0.0025 < np.nanmean(result.rms_m) < 0.004


def test_plug_in_gait_markers_alone_track_a_smooth_motion(subject_model):
    """Plug-in-Gait's two foot markers on the foot's long axis hardly see its roll (ankle
    rotX): with 2 mm noise that angle scatters by several degrees from frame to frame, which
    the default priors (toward the previous frame and the neutral pose) hold to a
    frame-to-frame change of at most 5.1 deg (13 deg without them)."""
    names = PLUG_IN_GAIT_FULL_BODY
    kinematics = MarkerKinematics(subject_model, names)
    q = smooth_trajectory(subject_model, 100, ik_position_bounds(subject_model))
    markers = synthetic_markers(kinematics, q, 0.002, np.random.default_rng(2))
    result = InverseKinematics(subject_model, names).solve(markers)
    error_deg = np.degrees(result.q[:, 3:] - q[:, 3:])
    assert np.sqrt(np.mean(error_deg**2)) < 2.0
    assert np.abs(np.diff(result.q[:, 3:], axis=0)).max() < np.radians(6.5)
    unsmoothed = InverseKinematics(subject_model, names).solve(
        markers, smoothing_m_per_rad=0, neutral_weight_m_per_rad=0
    )
    assert np.abs(np.diff(unsmoothed.q[:, 3:], axis=0)).max() > np.radians(10.0)


def test_missing_markers_are_weighted_out_and_bounds_hold(subject_model):
    model, cluster = with_clusters(subject_model)
    names = [*PLUG_IN_GAIT_FULL_BODY, *cluster]
    kinematics = MarkerKinematics(model, names)
    bounds = ik_position_bounds(model)
    q = smooth_trajectory(model, 40, bounds)
    # drive the right knee beyond its bound: IK must stop at the bound
    knee = model.dof_names.index("knee_right_rotY")
    q[:, knee] = bounds[knee, 0] - 0.1
    markers = synthetic_markers(kinematics, q, 0.0, np.random.default_rng(5))
    positions = markers.positions_m.copy()
    gap = names.index("RTIB")
    positions[10:20, gap] = np.nan
    positions[10:20, names.index("LTOE")] = 5.0  # a wild marker, weighted out below
    markers = dataclasses.replace(markers, positions_m=positions)
    result = InverseKinematics(model, names, weights={"LTOE": 0.0}).solve(markers)
    assert np.isnan(result.residuals_m[10:20, result.marker_names.index("RTIB")]).all()
    assert "LTOE" not in result.marker_names
    assert np.all(result.q[:, knee] >= bounds[knee, 0] - 1e-12)
    assert np.allclose(result.q[:, knee], bounds[knee, 0])
    others = [k for k, name in enumerate(model.dof_names) if "left" in name or "head" in name]
    assert np.degrees(np.abs(result.q[:, others] - q[:, others])).max() < 3.0
    for k in range(model.nq):
        assert np.all(result.q[:, k] >= bounds[k, 0] - 1e-12)
        assert np.all(result.q[:, k] <= bounds[k, 1] + 1e-12)


def test_unobserved_dofs_are_locked(subject_model):
    lower = [n for n in PLUG_IN_GAIT_FULL_BODY if n[1:] in ("ASI", "PSI", "THI", "KNE", "TIB")]
    lower += [n for n in PLUG_IN_GAIT_FULL_BODY if n[1:] in ("ANK", "HEE", "TOE")]
    kinematics = MarkerKinematics(subject_model, lower)
    q = smooth_trajectory(subject_model, 20, ik_position_bounds(subject_model))
    markers = synthetic_markers(kinematics, q, 0.0, np.random.default_rng(6))
    result = inverse_kinematics(subject_model, markers)
    assert "elbow_left_rotY" in result.locked_dofs
    assert "hip_left_rotY" not in result.locked_dofs
    assert np.allclose(result.angle("head_rotY"), 0.0)


def test_too_few_pelvis_markers_is_an_input_error(subject_model):
    labels = ("LASI", "LKNE", "RKNE", "LANK", "RANK", "LHEE", "RHEE", "LTOE", "RTOE")
    with pytest.raises(InputError, match="pelvis marker") as error:
        InverseKinematics(subject_model, labels, source="walk.c3d")
    assert "walk.c3d" in str(error.value)


def test_markers_never_recorded_lock_their_segments(subject_model):
    names = PLUG_IN_GAIT_FULL_BODY
    kinematics = MarkerKinematics(subject_model, names)
    q = smooth_trajectory(subject_model, 15, ik_position_bounds(subject_model))
    markers = synthetic_markers(kinematics, q, 0.0, np.random.default_rng(7))
    positions = markers.positions_m.copy()
    arm = [
        k
        for k, n in enumerate(names)
        if n[0] == "L" and n[1:] in ("UPA", "ELB", "FRM", "WRA", "WRB", "FIN")
    ]
    positions[:, arm] = np.nan  # listed in the file, never recorded
    markers = dataclasses.replace(markers, positions_m=positions)
    assert set(absent_marker_weights(markers)) == {names[k] for k in arm}
    result = inverse_kinematics(subject_model, markers)
    assert "elbow_left_rotY" in result.locked_dofs
    assert "elbow_right_rotY" not in result.locked_dofs


def test_first_frame_starts_from_the_pelvis_whatever_the_heading(subject_model):
    """A subject facing +y (yaw 1.5 rad) far from the origin, its pelvis markers missing in
    the first frames: the start from the pelvis markers still finds the pose."""
    names = PLUG_IN_GAIT_FULL_BODY
    kinematics = MarkerKinematics(subject_model, names)
    q = smooth_trajectory(subject_model, 30, ik_position_bounds(subject_model))
    q[:, 5] += 1.5
    q[:, 0] += 3.0
    markers = synthetic_markers(kinematics, q, 0.0, np.random.default_rng(8))
    positions = markers.positions_m.copy()
    pelvis = [k for k, n in enumerate(names) if n[1:] in ("ASI", "PSI")]
    positions[:4, pelvis] = np.nan
    markers = dataclasses.replace(markers, positions_m=positions)
    result = InverseKinematics(subject_model, names).solve(markers, smoothing_m_per_rad=0)
    assert np.isfinite(result.q).all()
    assert np.allclose(result.q[:4], result.q[4])  # frames before the first solvable one
    assert abs(result.q[10, 5] - q[10, 5]) < np.radians(1.0)
    assert np.nanmean(result.rms_m[4:]) < 0.002


def test_joint_range_is_a_member_or_its_string(subject_model):
    """``"anatomical"`` widens the hips beyond Table B.1 as ``JointRange.ANATOMICAL`` does;
    an unknown range names the option and the ranges allowed."""
    gait = ik_position_bounds(subject_model, "gait")
    wide = ik_position_bounds(subject_model, "anatomical")
    assert np.array_equal(wide, ik_position_bounds(subject_model, JointRange.ANATOMICAL))
    hip = subject_model.dof_names.index("hip_right_rotY")
    assert wide[hip, 0] < gait[hip, 0]
    with pytest.raises(InputError) as error:
        ik_position_bounds(subject_model, "elastic")
    assert error.value.field == "joint_range"
    assert "'gait'" in error.value.fix and "'anatomical'" in error.value.fix
