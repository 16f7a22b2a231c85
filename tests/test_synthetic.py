"""The synthetic gait trial: its physics, its C3D round trip and inverse kinematics on it."""

import json

import numpy as np
import pytest

from humoc.mocap import InverseKinematics, MarkerTrajectories, fill_gaps, load_trial
from humoc.mocap.synthetic import (
    noisy_markers,
    synthetic_walk,
    write_static_c3d,
    write_walk_c3d,
)
from humoc.model import DofKind


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk()


@pytest.fixture(scope="module")
def written(walk, tmp_path_factory):
    folder = tmp_path_factory.mktemp("synthetic")
    positions = noisy_markers(walk)
    return positions, load_trial(write_walk_c3d(walk, folder / "walk.c3d", positions))


def test_walk_is_plausible_gait(walk):
    model = walk.model
    weight = model.tree.total_mass_kg * 9.81
    assert walk.speed_m_s == pytest.approx(1.2, rel=0.03)
    assert 1.0 < walk.cycle_s < 1.4  # 86-120 steps/min
    assert walk.foot_slip_m < 0.005  # stance feet stay put
    bounds = np.array([d.position_bounds for d in model.tree.dofs])
    assert np.all(walk.q >= bounds[:, 0] - 1e-9) and np.all(walk.q <= bounds[:, 1] + 1e-9)
    kinds = [(e.kind.value, e.side.value) for e in walk.events]
    assert kinds[:4] == [
        ("heel_strike", "left"),
        ("toe_off", "right"),
        ("heel_strike", "right"),
        ("toe_off", "left"),
    ]
    strikes = [e.time_s for e in walk.events if e.kind.value == "heel_strike"]
    np.testing.assert_allclose(np.diff(strikes), walk.cycle_s / 2, rtol=1e-6)
    for plate in walk.plates:
        vertical = plate.force_n[:, 2]
        assert vertical.min() >= 0.0 and 1.0 < vertical.max() / weight < 1.7
        loaded = vertical > 50.0
        cop = plate.centre_of_pressure_m[loaded]
        low, high = plate.corners_m.min(axis=0), plate.corners_m.max(axis=0)
        assert np.all(cop[:, :2] >= low[:2]) and np.all(cop[:, :2] <= high[:2])
        assert cop[-1, 0] - cop[0, 0] > 0.15  # heel to toe
        shear = np.abs(plate.force_n[loaded, 0]) / vertical[loaded]
        assert shear.max() < 0.35


def test_c3d_round_trip(walk, written):
    positions, trial = written
    assert trial.markers.labels == walk.marker_labels
    assert trial.frame.up_axis == "+z" and trial.frame.walking_axis == "+x"
    np.testing.assert_allclose(trial.markers.positions_m, positions, atol=1e-6)
    assert np.isnan(trial.markers["LTOE"]).any()  # the gaps survive
    assert trial.mass_kg == pytest.approx(walk.model.subject.mass_kg)
    assert trial.height_m == pytest.approx(walk.model.subject.height_m)
    assert [(e.kind, e.side) for e in trial.events] == [(e.kind, e.side) for e in walk.events]
    np.testing.assert_allclose(
        [e.time_s for e in trial.events], [e.time_s for e in walk.events], atol=1e-5
    )
    assert len(trial.force_plates) == len(walk.plates) == 3
    for read, truth in zip(trial.force_plates, walk.plates, strict=True):
        n = read.time_s.size
        np.testing.assert_allclose(read.time_s, truth.time_s[:n], atol=1e-9)
        np.testing.assert_allclose(read.force_n, truth.force_n[:n], atol=1e-3)
        loaded = truth.force_n[:n, 2] > 50.0
        np.testing.assert_allclose(
            read.centre_of_pressure_m[loaded], truth.centre_of_pressure_m[:n][loaded], atol=1e-6
        )
        np.testing.assert_allclose(
            read.free_moment_nm[loaded], truth.free_moment_nm[:n][loaded], atol=1e-3
        )
        np.testing.assert_allclose(read.corners_m, truth.corners_m, atol=1e-6)


def test_static_trial_stands_on_the_floor(walk, tmp_path):
    trial = load_trial(write_static_c3d(walk.model, tmp_path / "static.c3d"))
    heels = np.nanmean(trial.markers["LHEE"], axis=0)
    assert trial.markers.n_frames == 100 and 0.0 < heels[2] < 0.08
    assert trial.frame.up_axis == "+z"


def test_inverse_kinematics_recovers_the_joint_angles(walk, written):
    positions, _ = written
    markers = fill_gaps(MarkerTrajectories(walk.marker_labels, positions, walk.rate_hz, 0.0))
    result = InverseKinematics(walk.model, walk.marker_labels).solve(markers)
    rotations = [k for k, d in enumerate(walk.model.tree.dofs) if d.kind is DofKind.ROTATION]
    error = np.degrees(np.abs(result.q[:, rotations] - walk.q[:, rotations]))
    # 1 mm marker noise and three gaps, Plug-in-Gait markers only: about 0.7 deg RMS (the
    # issue's bound is 1 deg), the worst a few degrees (ankle roll)
    assert np.sqrt(np.mean(error**2)) < 1.0
    assert error.max() < 8.0
    assert np.abs(result.q[:, :3] - walk.q[:, :3]).max() < 0.005


def test_synthetic_command(tmp_path, capsys):
    from humoc.cli.main import main

    out = tmp_path / "trial"
    assert main(["synthetic", "--out", str(out), "--duration", "2", "--quiet"]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["command"] == "synthetic" and results["frames"] == 200
    assert results["subject"]["name"] == "adult-male-average"
    trial = load_trial(out / results["files"]["walk"])
    assert len(trial.events) == len(results["events"])
    assert {p.name for p in trial.force_plates} == set(results["force_plates"])
    assert main(["synthetic", "--out", str(tmp_path / "x"), "--speed", "3"]) == 2
    assert "--speed" in capsys.readouterr().err
