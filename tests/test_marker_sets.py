"""Loading what real files contain: duplicated labels, rounded TRC clocks, label spellings,
marker sets recognised from their labels, body mass from the plates, a trial that is no walk.

Every file here is written by the test itself (C3D through ezc3d, TRC as text)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from humoc.anthropometry import Subject
from humoc.cli.main import EXIT_BAD_INPUT, main
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import ForcePlateRecord, load_trial
from humoc.mocap.body_size import (
    body_size,
    check_walking,
    height_from_markers,
    mass_from_plates,
    mass_from_supported_frames,
)
from humoc.mocap.inverse_kinematics import InverseKinematics
from humoc.mocap.labels import merge_duplicates, normalise_label
from humoc.mocap.marker_definitions import bundled_marker_sets, resolve_markers
from humoc.mocap.opensim_files import read_storage
from humoc.mocap.scaling import (
    BodyMeasurements,
    joint_centres,
    nearest_segments,
    scale_model,
    scale_model_from_walk,
    sex_note,
    subject_of,
)
from humoc.mocap.synthetic import write_synthetic_trial
from humoc.model import build_gait_model

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"

#: A lower-body subject standing at the origin facing +x, z up [mm]: Plug-in-Gait names.
PIG_LOWER = {
    "LASI": (100, 120, 950),
    "RASI": (100, -120, 950),
    "LPSI": (-60, 50, 980),
    "RPSI": (-60, -50, 980),
    "LTHI": (30, 160, 700),
    "RTHI": (30, -160, 700),
    "LKNE": (0, 150, 500),
    "RKNE": (0, -150, 500),
    "LTIB": (20, 140, 300),
    "RTIB": (20, -140, 300),
    "LANK": (0, 130, 80),
    "RANK": (0, -130, 80),
    "LHEE": (-50, 100, 40),
    "RHEE": (-50, -100, 40),
    "LTOE": (130, 110, 30),
    "RTOE": (130, -110, 30),
}


def _frames(base: dict, n_frames: int, speed_mm_per_frame: float = 0.0) -> np.ndarray:
    drift = speed_mm_per_frame * np.arange(n_frames)
    return np.array([[np.add(p, (d, 0, 0)) for p in base.values()] for d in drift], float)


def write_trc(path: Path, labels, positions_mm, rate=100.0, times=None, time_format="{:.5f}"):
    n_frames = positions_mm.shape[0]
    times = np.arange(n_frames) / rate if times is None else times
    lines = [
        "PathFileType\t4\t(X/Y/Z)\ttest.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{rate:g}\t{rate:g}\t{n_frames}\t{len(labels)}\tmm\t{rate:g}\t1\t{n_frames}",
        "Frame#\tTime\t" + "\t\t\t".join(labels),
        "\t\t" + "\t".join(f"{a}{i + 1}" for i in range(len(labels)) for a in "XYZ"),
        "",
    ]
    for k in range(n_frames):
        cells = ["" if np.isnan(v) else f"{v:.4f}" for v in positions_mm[k].ravel()]
        lines.append(f"{k + 1}\t{time_format.format(times[k])}\t" + "\t".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_c3d(path: Path, labels, positions_mm, rate=100.0) -> Path:
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points = np.ones((4, len(labels), positions_mm.shape[0]))
    points[:3] = np.transpose(np.nan_to_num(positions_mm), (2, 1, 0))  # zeros are gaps
    c3d["data"]["points"] = points
    c3d.write(str(path))
    return path


# ---------------------------------------------------------------- duplicated labels


def test_a_duplicated_empty_label_keeps_the_copy_with_data(tmp_path):
    labels = [*PIG_LOWER, "RKNE", "LANK"]
    positions = _frames(PIG_LOWER, 30, 10.0)
    positions = np.concatenate([positions, np.full((30, 2, 3), np.nan)], axis=1)
    loaded = load_trial(write_c3d(tmp_path / "dup.c3d", labels, positions))
    assert loaded.markers.labels == tuple(PIG_LOWER)
    np.testing.assert_allclose(loaded.markers["RKNE"], positions[:, 7] / 1000.0, atol=1e-6)
    notes = " ".join(loaded.notes)
    assert "RKNE is stored 2 times" in notes and "copy that holds data" in notes
    assert "LANK is stored 2 times" in notes


def test_duplicated_labels_with_different_data_are_refused_naming_both(tmp_path):
    labels = [*PIG_LOWER, "RKNE"]
    positions = _frames(PIG_LOWER, 30, 10.0)
    moved = positions[:, [7]] + (0.0, 0.0, 50.0)  # the second RKNE 5 cm higher
    path = write_c3d(tmp_path / "conflict.c3d", labels, np.concatenate([positions, moved], 1))
    with pytest.raises(InputError, match=r"'RKNE' \(point 8\) and 'RKNE' \(point 17\)") as error:
        load_trial(path)
    assert "0.05 m" in str(error.value) and "conflict.c3d" in str(error.value)


def test_duplicated_copies_that_agree_or_split_the_frames_are_merged():
    positions = np.full((10, 3, 3), np.nan)
    track = np.linspace(0.0, 1.0, 10)[:, None] * (1.0, 0.0, 0.0)
    positions[:6, 0] = track[:6]  # the first copy holds frames 0-5
    positions[4:, 2] = track[4:]  # the second (spelled differently) frames 4-9
    positions[:, 1] = 2.0
    labels, merged, notes = merge_duplicates(["A:RKNE", "LKNE", "r_kne"], positions)
    assert labels == ["A:RKNE", "LKNE"]
    np.testing.assert_allclose(merged[:, 0], track)
    assert "merged into one" in notes[0]


# ---------------------------------------------------------------- TRC clock


def test_trc_time_rounded_to_its_printed_precision_is_accepted(tmp_path):
    positions = _frames(PIG_LOWER, 90, 20.0)
    path = write_trc(tmp_path / "rounded.trc", list(PIG_LOWER), positions, 60.0, None, "{:.3f}")
    loaded = load_trial(path)
    assert loaded.markers.rate_hz == 60.0
    np.testing.assert_allclose(np.diff(loaded.markers.time_s), 1.0 / 60.0, rtol=1e-12)
    assert any("printed to 3 decimals" in note for note in loaded.notes)


def test_trc_time_that_disagrees_with_its_rate_is_refused(tmp_path):
    positions = _frames(PIG_LOWER, 90, 20.0)
    times = np.arange(90) / 50.0  # a 50 Hz clock under a 60 Hz header
    path = write_trc(tmp_path / "wrong.trc", list(PIG_LOWER), positions, 60.0, times)
    with pytest.raises(InputError, match="TRC Time.*60 Hz gives") as error:
        load_trial(path)
    assert "DataRate" in error.value.fix


def test_mot_time_rounded_to_its_printed_precision_becomes_the_regular_clock(tmp_path):
    def write(path, times):
        rows = [f"{t:.3f}\t{np.sin(t):.6f}" for t in times]
        path.write_text("grf\nversion=1\nendheader\ntime\tvalue\n" + "\n".join(rows) + "\n")
        return read_storage(path)

    rounded = write(tmp_path / "rounded.mot", np.arange(601) / 600.0)
    np.testing.assert_allclose(np.diff(rounded.time_s), 1.0 / 600.0, rtol=1e-9)
    assert "printed to 3 decimals" in rounded.notes[0]
    variable = np.cumsum(np.r_[0.0, np.full(50, 0.01), np.full(50, 0.002)])
    kept = write(tmp_path / "variable.mot", variable)
    np.testing.assert_allclose(kept.time_s, np.round(variable, 3))  # a variable step is kept
    assert kept.notes == ()


# ---------------------------------------------------------------- label spellings and sets


@pytest.mark.parametrize(
    "spelling", ["RASI", "Subject:RASI", "A22:RASI", "rasi", " r_asi ", "R.ASI", "r asi"]
)
def test_label_spellings_normalise_alike(spelling):
    assert normalise_label(spelling) == "RASI"


def test_prefixed_spaced_and_dotted_labels_become_plug_in_gait_markers(tmp_path):
    spellings = {
        "LASI": "Subject:L.ASIS",
        "RASI": "r asis",
        "LPSI": "L_PSIS",
        "RPSI": "R.PSIS",
        "LKNE": "A22:lkne",
        "RKNE": "rkne",
        "LHEE": "l heel",
        "RHEE": "R_HEEL",
        "LTOE": "L TOE",
        "RTOE": "r.toe",
        "LANK": "l ank",
        "RANK": "R ANK",
    }
    labels = [spellings.get(name, name) for name in PIG_LOWER]
    loaded = load_trial(write_trc(tmp_path / "spelled.trc", labels, _frames(PIG_LOWER, 20)))
    assert set(PIG_LOWER) <= set(loaded.markers.labels)
    np.testing.assert_allclose(loaded.markers["RASI"][0], np.array(PIG_LOWER["RASI"]) / 1000)


def _isb_labels() -> dict[str, tuple]:
    """ISB/CAST names of a lower body, with both metatarsal heads, epicondyles, malleoli."""
    points = {}
    for s, y in (("L", 1), ("R", -1)):
        points[f"{s}_IAS"] = (100, y * 120, 950)
        points[f"{s}_IPS"] = (-60, y * 50, 980)
        points[f"{s}_FLE"] = (0, y * 150, 500)
        points[f"{s}_FME"] = (0, y * 50, 500)
        points[f"{s}_FAL"] = (0, y * 130, 80)
        points[f"{s}_TAM"] = (10, y * 60, 90)
        points[f"{s}_FCC"] = (-50, y * 100, 40)
        points[f"{s}_FM1"] = (150, y * 70, 30)
        points[f"{s}_FM5"] = (110, y * 140, 30)
        points[f"{s}_TH1"] = (30, y * 160, 700)
        points[f"{s}_SH1"] = (20, y * 140, 300)
    points["EXTRA"] = (0, 0, 1200)
    return points


def test_isb_landmarks_are_recognised_with_the_toe_as_the_mean_of_the_metatarsals(tmp_path):
    points = _isb_labels()
    loaded = load_trial(write_trc(tmp_path / "isb.trc", list(points), _frames(points, 20)))
    use = loaded.marker_set
    assert use.name == "isb-cast" and use.chosen_by == "labels"
    assert use.tried["isb-cast"] > max(n for name, n in use.tried.items() if name != "isb-cast")
    for side, y in (("L", 1), ("R", -1)):
        toe = loaded.markers[f"{side}TOE"][0] * 1000
        np.testing.assert_allclose(toe, (130, y * 105, 30), atol=1e-6)
        assert f"{side}KNM" in loaded.markers.labels and f"{side}MED" in loaded.markers.labels
        assert use.attachments[f"{side}_TH1"] == ("thigh_left" if side == "L" else "thigh_right")
    assert use.defined["RTOE"] == ("R_FM1", "R_FM5")
    assert use.unused == ("EXTRA",)
    assert "EXTRA" in use.describe()


def test_a_helen_hayes_bts_recording_is_recognised(tmp_path):
    names = {
        "LASI": "l asis",
        "RASI": "r asis",
        "LTHI": "l bar 1",
        "RTHI": "r bar 1",
        "LKNE": "l knee 1",
        "RKNE": "r knee 1",
        "LTIB": "l bar 2",
        "RTIB": "r bar 2",
        "LHEE": "l heel",
        "RHEE": "r heel",
        "LTOE": "l met",
        "RTOE": "r met",
    }
    base = {names[k]: v for k, v in PIG_LOWER.items() if k in names}
    base["sacrum"] = (-70, 0, 990)
    loaded = load_trial(write_c3d(tmp_path / "bts.c3d", list(base), _frames(base, 20)))
    assert loaded.marker_set.name == "helen-hayes"
    assert {"SACR", "LTHI", "RTIB", "LTOE"} <= set(loaded.markers.labels)


def test_a_marker_set_file_with_means_clusters_and_weights(tmp_path):
    points = {f"P{k}": p for k, p in enumerate(PIG_LOWER.values())}
    names = dict(zip(PIG_LOWER, points, strict=True))
    definition = {
        "name": "my-lab",
        "required": ["{S}ASI", "LPSI|RPSI"],
        "markers": {
            "LASI": names["LASI"],
            "RASI": names["RASI"],
            "LPSI": {"label": names["LPSI"], "weight": 0.5},
            "RPSI": [names["RPSI"]],
            "LKNE": {"mean": [names["LKNE"], names["LANK"]]},
        },
        "clusters": {"shank_{side}": {"labels": ["{S}X"], "weight": 0.25}},
    }
    file = tmp_path / "my-lab.json"
    file.write_text(json.dumps(definition))
    labels = [*points, "LX", "RX"]
    positions = _frames({**points, "LX": (0, 140, 300), "RX": (0, -140, 300)}, 5) / 1000.0
    out, values, _, use = resolve_markers(labels, positions, str(file))
    assert use.name == "my-lab" and use.chosen_by == "given"
    assert out[:2] == ["LASI", "RASI"]
    np.testing.assert_allclose(
        values[0, out.index("LKNE")], (np.array(PIG_LOWER["LKNE"]) + PIG_LOWER["LANK"]) / 2000
    )
    assert use.weights == {"LPSI": 0.5, "LX": 0.25, "RX": 0.25}
    assert use.attachments == {"LX": "shank_left", "RX": "shank_right"}
    missing = {**definition, "required": ["LASI", "T10"]}
    file.write_text(json.dumps(missing))
    with pytest.raises(InputError, match="requires: T10"):
        resolve_markers(labels, positions, str(file))


def test_a_file_no_known_set_fits_names_every_set_and_how_to_write_one(tmp_path):
    points = {f"M{k:02d}": p for k, p in enumerate(PIG_LOWER.values())}
    path = write_trc(tmp_path / "unknown.trc", list(points), _frames(points, 10))
    with pytest.raises(InputError, match="no known marker set fits") as error:
        load_trial(path)
    text = str(error.value)
    for definition in bundled_marker_sets():
        assert f"{definition.name} lacks" in text
    assert "plug-in-gait lacks LASI, RASI" in text
    assert "--marker-set FILE" in error.value.fix and "docs/mocap.md" in error.value.fix


def test_every_bundled_set_recognises_its_own_labels():
    """Each set, written with its first alternatives, is the set chosen for those labels."""
    for definition in bundled_marker_sets():
        labels = []
        for source in definition.markers.values():
            labels += list(source.labels if source.mean else source.labels[:1])
        labels += [label for cluster in definition.clusters.values() for label in cluster]
        labels = list(dict.fromkeys(labels))
        positions = np.zeros((1, len(labels), 3)) + np.arange(len(labels))[None, :, None]
        _, _, _, use = resolve_markers(labels, positions)
        assert use.name == definition.name, (definition.name, use.tried)


# ---------------------------------------------------------------- body mass and height


@pytest.fixture(scope="module")
def synthetic_files(tmp_path_factory):
    return write_synthetic_trial(tmp_path_factory.mktemp("synthetic"))


def test_body_mass_from_the_plates_of_a_synthetic_walk_within_one_percent(synthetic_files):
    """Both estimators of a walk weigh the generating mass within 1 %: the stride impulse
    (chosen: three clean plate stances) and the plate-supported frames (its fallback)."""
    walk = load_trial(synthetic_files["walk"])
    estimate = mass_from_plates(walk)
    assert estimate is not None and estimate.method.startswith("stride impulse")
    assert estimate.value == pytest.approx(walk.mass_kg, rel=0.01)
    supported = mass_from_supported_frames(walk)
    assert supported.method.startswith("plate-supported")
    assert supported.value == pytest.approx(walk.mass_kg, rel=0.01)
    assert supported.frames > 50
    stripped = dataclasses.replace(walk, mass_kg=None, mass_source=None)
    size = body_size(stripped, None, None, 1.75)
    assert size.mass_source == "force plates" and size.height_source == "given"
    assert size.to_dict()["mass_estimate"]["spread"] > 0


def test_a_stored_mass_the_plates_contradict_is_reported(synthetic_files):
    """A stored mass is used as stored, and the plates' weighing is kept beside it: within 1 %
    of the generating mass no note; with the file's mass 10 % high, a note with both numbers
    and the difference, and results' ``mass_check`` saying the same."""
    walk = load_trial(synthetic_files["walk"])
    size = body_size(walk, None, None, 1.75)
    assert size.mass_source == "file" and size.mass_kg == walk.mass_kg
    assert size.mass_check is not None and abs(size.mass_check_percent) < 1.0
    assert size.mass_note() is None
    heavy = dataclasses.replace(walk, mass_kg=1.1 * walk.mass_kg)
    size = body_size(heavy, None, None, 1.75)
    assert size.mass_kg == pytest.approx(1.1 * walk.mass_kg)
    assert size.mass_check_percent == pytest.approx(100 * (1 / 1.1 - 1), abs=1.0)
    note = size.mass_note()
    assert note is not None and "force plates weigh" in note and "-9." in note
    assert size.to_dict()["mass_check"]["difference_percent"] == size.mass_check_percent
    given = body_size(heavy, None, 70.0, 1.75)
    assert given.mass_source == "given" and given.mass_check is not None


def test_quiet_standing_on_a_plate_weighs_the_subject(tmp_path):
    n, rate, mass = 200, 100.0, 64.0
    path = write_trc(tmp_path / "standing.trc", list(PIG_LOWER), _frames(PIG_LOWER, n))
    trial = load_trial(path)
    rng = np.random.default_rng(1)
    force = np.zeros((2 * n, 3))  # the plate at twice the marker rate
    force[:, 2] = mass * 9.81 * (1 + 0.003 * rng.standard_normal(2 * n))
    plate = ForcePlateRecord(
        "FP1",
        np.arange(2 * n) / (2 * rate),
        force,
        np.zeros((2 * n, 3)),
        np.zeros((2 * n, 3)),
        np.full((4, 3), np.nan),
    )
    estimate = mass_from_plates(dataclasses.replace(trial, force_plates=(plate,)))
    assert estimate.method == "quiet standing"
    assert estimate.value == pytest.approx(mass, rel=0.002)
    assert 0.0005 * mass < estimate.spread < 0.003 * mass  # the noise, averaged in pairs


def test_height_from_the_static_markers_of_the_synthetic_subject(synthetic_files):
    static = load_trial(synthetic_files["static"])
    estimate = height_from_markers(static)
    assert estimate.source == "static markers" and estimate.method.startswith("head")
    assert estimate.value == pytest.approx(static.height_m, rel=0.04)


def test_a_sex_neither_given_nor_stored_is_unspecified_and_said(tmp_path, synthetic_files):
    walk = load_trial(synthetic_files["walk"])
    assert walk.sex in ("female", "male")  # the synthetic C3D stores it
    assert subject_of(walk, None, None, None).sex == walk.sex
    assert sex_note(subject_of(walk, None, None, None)) is None
    assert subject_of(walk, None, None, "male").sex == "male"
    plain = load_trial(write_trc(tmp_path / "plain.trc", list(PIG_LOWER), _frames(PIG_LOWER, 5)))
    subject = subject_of(plain, 70.0, 1.75, None)
    assert subject.sex == "unspecified"
    assert "--sex female or --sex male" in sex_note(subject)


# ---------------------------------------------------------------- walking check, scaling


def test_a_trial_whose_markers_do_not_move_is_refused_as_no_walk(tmp_path):
    still = load_trial(write_c3d(tmp_path / "still.c3d", list(PIG_LOWER), _frames(PIG_LOWER, 50)))
    with pytest.raises(InputError, match="not a walking trial") as error:
        check_walking(still)
    text = str(error.value)
    assert "travel 0 m" in text and "coordinates are constant" in text
    walking = _frames(PIG_LOWER, 100, 12.0)
    check_walking(load_trial(write_c3d(tmp_path / "walk.c3d", list(PIG_LOWER), walking)))


def test_knee_and_ankle_centres_from_medial_and_lateral_markers():
    pose = {name: np.array(p, float) / 1000.0 for name, p in PIG_LOWER.items()}
    pose["RKNM"] = np.array((0.0, -0.05, 0.5))
    pose["LMED"] = np.array((0.01, 0.06, 0.09))
    centres, _, _ = joint_centres(pose, BodyMeasurements.defaults(1.75))
    np.testing.assert_allclose(centres["knee_right"], (pose["RKNE"] + pose["RKNM"]) / 2)
    np.testing.assert_allclose(centres["ankle_left"], (pose["LANK"] + pose["LMED"]) / 2)
    # Without the medial marker: half the default width plus the marker radius, medially.
    expected_left_knee = pose["LKNE"][1] - (0.5 * 0.06 * 1.75 + 0.007)
    assert centres["knee_left"][1] == pytest.approx(expected_left_knee, abs=2e-3)


def test_scaling_from_the_walk_itself_agrees_with_the_static_trial(synthetic_files):
    """No static trial: the model scaled on a frame of the walk has the segment lengths the
    static trial gives and fits the walk's markers."""
    walk = load_trial(synthetic_files["walk"])
    from_walk = scale_model_from_walk(walk, sex=walk.sex)
    assert any("scaled from frame" in note for note in from_walk.notes)
    from_static = scale_model(load_trial(synthetic_files["static"]), sex=walk.sex)
    for segment in ("thigh_right", "thigh_left", "shank_right", "shank_left"):
        assert from_walk.length_sources[segment] == "markers"
        assert from_walk.segment_lengths[segment] == pytest.approx(
            from_static.segment_lengths[segment], rel=0.03
        ), segment
    markers = walk.markers
    window = type(markers)(markers.labels, markers.positions_m[40:80], markers.rate_hz, 0.0)
    result = InverseKinematics(from_walk.model, window.labels, source=walk.source).solve(window)
    assert float(np.nanmean(result.rms_m)) < 0.01


# ---------------------------------------------------------------- the shared recordings

needs_data = pytest.mark.skipif(not DATA.is_dir(), reason=f"recordings not found at {DATA}")

#: recording -> (the set recognised, labels it must leave out of the set)
RECOGNISED = {
    "labs/ezc3d_BTS_walk.c3d": ("helen-hayes", {"SCR1", "SCR2", "SCL1", "SCL2"}),
    "labs/c3dorg_codamotion_gaitwands.c3d": ("codamotion", {"Marker56"}),
    "labs/c3dorg_ist_gait.c3d": ("c-motion", {"ROFF"}),
    "labs/c3dorg_ist_static.c3d": ("c-motion", {"ROFF"}),
    "labs/c3dorg_vicon_cgm24_walk.c3d": ("plug-in-gait", set()),
    "labs/c3dorg_gait_pig_prefixed.c3d": ("plug-in-gait", set()),
    "labs/c3dorg_newwalk_duplicates.c3d": ("helen-hayes", set()),
    "gait_trc_mot/osm_rajagopal_motion_capture_walk.trc": ("opensim-rajagopal", {"R.Clavicle"}),
    "sit_to_stand/nimble_Subject4_static1.trc": ("nimble-sts", {"L_HJC", "R_Sternum"}),
}


@needs_data
@pytest.mark.parametrize("name", sorted(RECOGNISED))
def test_the_lab_recordings_are_recognised(name):
    trial = load_trial(DATA / name)
    expected, unused = RECOGNISED[name]
    assert trial.marker_set.name == expected
    assert unused <= set(trial.marker_set.unused)
    for label in ("LASI", "RASI", "LKNE", "RKNE", "LTOE", "RTOE"):
        assert label in trial.markers.labels, label
    if name.endswith("duplicates.c3d"):
        assert sum("stored 2 times" in note for note in trial.notes) == 4
    if "cgm24" in name:
        assert trial.marker_set.attachments["LTHAP"] == "thigh_left"
        assert not any("CGM" in label for label in trial.markers.labels)  # model outputs


@needs_data
@pytest.mark.parametrize(
    "name, tolerance",
    [
        ("labs/c3dorg_vicon_cgm24_walk.c3d", 0.02),
        ("gait_multistride/btk_FunctionalWalk.c3d", 0.02),
        # FP3 reads -10.7 N unloaded; with that offset removed the plates weigh 60.7 kg
        ("gait_multistride/btk_FunctionalStatic.c3d", 0.015),
        ("gait_fullbody/btk_PiG_Calibration-FlatFoot-Full.c3d", 0.03),
        ("gait_fullbody/btk_PiG_Motion-FlatFoot-Full.c3d", 0.05),
        ("gait_multistride/c3dparser_RCH.08.c3d", 0.05),
    ],
)
def test_the_plates_weigh_the_subjects_whose_files_store_a_mass(name, tolerance):
    trial = load_trial(DATA / name)
    estimate = mass_from_plates(trial)
    assert estimate.value == pytest.approx(trial.mass_kg, rel=tolerance)


@needs_data
def test_the_nexgen_standing_file_is_refused_as_no_walk():
    trial = load_trial(DATA / "labs/c3dorg_nexgen_noplates.c3d")
    with pytest.raises(InputError, match="not a walking trial") as error:
        check_walking(trial)
    assert "travel 0 m" in str(error.value) and "span 1.7" in str(error.value)
    assert mass_from_plates(trial) is None


def test_marker_set_and_marker_map_together_are_refused(tmp_path, capsys):
    path = write_trc(tmp_path / "t.trc", list(PIG_LOWER), _frames(PIG_LOWER, 5))
    argv = ["ik", str(path), "--marker-set", "plug-in-gait", "--marker-map", "x.json"]
    assert main([*argv, "--sex", "male", "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert "--marker-set: given together with --marker-map" in capsys.readouterr().err
    assert load_trial(path, "plug-in-gait").marker_set.chosen_by == "given"


def test_attachment_by_nearest_segment_puts_a_calcaneus_marker_on_the_foot():
    """A point 5 cm below and 3 cm behind the ankle centre is as near the shank's axis
    (clipped at the ankle) as the foot's: it lies beyond the shank's end, so it goes to the
    foot; a point 6 cm lateral of the knee centre stays on the thigh, one 10 cm below it on
    the shank."""
    model = build_gait_model(Subject("female", 1.65, 60.0))
    q = np.zeros(model.nq)
    frames = np.asarray(ModelFunctions(model).segment_frames(q)).reshape(-1, 4, 4)
    origin = {s.name: frames[k][:3, 3] for k, s in enumerate(model.tree.segments)}
    ankle, knee = origin["foot_right"], origin["shank_right"]
    lateral = frames[[s.name for s in model.tree.segments].index("shank_right")][:3, 1]
    points = {
        "RCALC": ankle + np.array([-0.03, 0.0, -0.05]),
        "RKNE_like": knee - 0.06 * lateral,
        "RTIB_like": knee + np.array([0.0, 0.0, -0.10]) - 0.05 * lateral,
    }
    assigned, skipped = nearest_segments(model, q, points)
    assert skipped == []
    assert assigned == {
        "RCALC": "foot_right",
        "RKNE_like": "thigh_right",
        "RTIB_like": "shank_right",
    }
