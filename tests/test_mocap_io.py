"""Motion-capture input: C3D/TRC/MOT readers on the real recordings, frames, marker maps."""

from __future__ import annotations

import json
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.mocap import EventKind, MarkerTrajectories, Side, load_trial
from humoc.mocap.events import (
    EventMethod,
    compare_with_file_events,
    detect_gait_events,
    plate_contacts,
)
from humoc.mocap.gaps import fill_gaps, low_pass, recorded_mask, zero_lag_gain
from humoc.mocap.marker_sets import (
    PLUG_IN_GAIT,
    as_marker_map,
    is_model_output,
    load_marker_map,
    strip_prefix,
)
from humoc.mocap.opensim_files import read_storage, write_storage
from humoc.mocap.plates import resample_force_plate

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
needs_data = pytest.mark.skipif(not DATA.is_dir(), reason=f"recordings not found at {DATA}")

PIG_WALK = "gait_fullbody/btk_PiG_Motion-FlatFoot-Full.c3d"
PIG_STATIC = "gait_fullbody/btk_PiG_Calibration-FlatFoot-Full.c3d"
RCH_WALK = "gait_multistride/c3dparser_RCH.08.c3d"
FUNCTIONAL_WALK = "gait_multistride/btk_FunctionalWalk.c3d"
RAJAGOPAL_WALK = "gait_trc_mot/osm_rajagopal_motion_capture_walk.trc"
RAJAGOPAL_GRF = "gait_trc_mot/osm_rajagopal_grf_walk.mot"
STS = "sit_to_stand/nimble_Subject4_STS1.trc"
STS_GRF = "sit_to_stand/nimble_Subject4_STS1_grf.mot"

#: Every recording, its file up axis, and whether the subject walks in it.
RECORDINGS = {
    PIG_WALK: ("+z", True),
    PIG_STATIC: ("+z", False),
    RCH_WALK: ("+z", True),
    "gait_multistride/c3dparser_RCH.01_static.c3d": ("+z", False),
    FUNCTIONAL_WALK: ("+z", True),
    "gait_multistride/btk_FunctionalStatic.c3d": ("+z", False),
    RAJAGOPAL_WALK: ("+y", True),
    "gait_trc_mot/osm_rajagopal_static_walk_1.trc": ("+y", False),
    STS: ("+y", False),
    "sit_to_stand/nimble_Subject4_static1.trc": ("+y", False),
    "labs/ezc3d_BTS_walk.c3d": ("+y", True),
    "labs/c3dorg_codamotion_gaitwands.c3d": ("+z", True),
    "labs/c3dorg_ist_gait.c3d": ("+z", True),
    "labs/c3dorg_ist_static.c3d": ("+z", False),
    "labs/c3dorg_vicon_cgm24_walk.c3d": ("+z", True),
    "labs/c3dorg_gait_pig_prefixed.c3d": ("+z", True),
    "labs/c3dorg_newwalk_duplicates.c3d": ("+z", True),
    "labs/c3dorg_nexgen_noplates.c3d": ("+y", False),
}
FORCES = {RAJAGOPAL_WALK: RAJAGOPAL_GRF, STS: STS_GRF}

_cache: dict[str, object] = {}


def trial(name: str):
    """Each recording is read once per test session."""
    if name not in _cache:
        forces = DATA / FORCES[name] if name in FORCES else None
        _cache[name] = load_trial(DATA / name, forces=forces)
    return _cache[name]


def pelvis_centre(markers) -> np.ndarray:
    """Mean of the recorded ASIS markers per frame; NaN in frames where neither is recorded."""
    columns = [markers.index(label) for label in ("LASI", "RASI") if label in markers.labels]
    positions = markers.positions_m[:, columns, :]
    seen = np.isfinite(positions)
    count = seen.sum(axis=1)
    total = np.where(seen, positions, 0.0).sum(axis=1)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


@needs_data
def test_every_recording_in_the_shared_folder_is_listed():
    on_disk = {str(p.relative_to(DATA)) for p in DATA.rglob("*") if p.suffix in (".c3d", ".trc")}
    assert on_disk == set(RECORDINGS)


@needs_data
@pytest.mark.parametrize("name", sorted(RECORDINGS))
def test_recording_loads_in_the_internal_frame(name):
    loaded = trial(name)
    up, walks = RECORDINGS[name]
    frame = loaded.frame
    rotation = np.asarray(frame.rotation)
    assert frame.up_axis == up
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    markers = loaded.markers
    assert markers.positions_m.shape == (markers.n_frames, len(markers.labels), 3)
    assert not np.all(markers.positions_m == 0.0, axis=2).any()  # zeros are gaps
    # Left markers are to the left (+y), whatever the file's axes were.
    left_minus_right = np.nanmean(markers["LASI"] - markers["RASI"], axis=0)
    assert 0.15 < left_minus_right[1] < 0.35
    assert abs(left_minus_right[0]) < 0.08
    foot_labels = [label for label in ("LHEE", "RHEE", "LTOE", "RTOE") if label in markers.labels]
    feet = markers.positions_m[:, [markers.index(label) for label in foot_labels], :]
    floor = np.nanmin(feet[..., 2])
    assert -0.05 < floor < 0.15
    pelvis_height = np.nanpercentile(pelvis_centre(markers)[:, 2], 99) - floor
    assert 0.7 < pelvis_height < 1.15
    if "LFHD" in markers.labels and not np.isnan(markers["LFHD"]).all():
        head = np.nanmean(markers["LFHD"][:, 2]) - floor
        assert 1.4 < head < 2.0
    centre = pelvis_centre(markers)
    seen = np.flatnonzero(np.isfinite(centre).all(axis=1))  # first and last recorded frames
    progression = np.diff(centre[[seen[0], seen[-1]], :], axis=0).ravel()
    if walks:
        assert progression[0] > 1.0  # walking along +x
        assert abs(progression[1]) < 0.3 * progression[0]
        assert "displacement" not in frame.walking_axis
    else:
        assert np.linalg.norm(progression[:2]) < 0.5


@needs_data
def test_c3d_subject_events_and_model_outputs():
    walk = trial(PIG_WALK)
    assert walk.mass_kg == pytest.approx(47.5)
    assert walk.height_m == pytest.approx(1.505)
    assert trial(RCH_WALK).height_m == pytest.approx(1.629)
    # PiG stores EVENT:TIMES flattened [min, sec, ...]; RCH as a 2 x n array.
    assert len(walk.events) == 12
    assert len(trial(RCH_WALK).events) == 13
    times = [e.time_s for e in walk.events]
    assert times == sorted(times) and times[0] == pytest.approx(1.53, abs=1e-6)
    strikes = [e for e in walk.events if e.kind is EventKind.HEEL_STRIKE and e.side is Side.RIGHT]
    assert [round(e.time_s, 2) for e in strikes] == [1.53, 2.54, 3.57, 4.59]
    assert {e.source for e in walk.events} == {"file"}
    # Model outputs are apart from markers.
    for label in ("CentreOfMass", "PELO", "LFEA", "LHipAngles", "LKneeMoment", "LHipPower"):
        assert label in walk.model_outputs and label not in walk.markers.labels
    assert set(PLUG_IN_GAIT.labels) - {"SACR", "LUPA", "RUPA", "LFRM", "RFRM"} <= set(
        walk.markers.labels
    )
    assert PLUG_IN_GAIT.missing(walk.markers.labels, full_body=True) == ()
    # Vicon's centre of mass, converted like the markers, lies near the pelvis centre.
    centre_of_mass = walk.model_outputs["CentreOfMass"]
    offset = np.nanmean(centre_of_mass - pelvis_centre(walk.markers), axis=0)
    assert np.linalg.norm(offset[:2]) < 0.1
    assert 0.7 < np.nanmean(centre_of_mass[:, 2]) < 0.95


@needs_data
def test_absolute_time_and_plate_intervals():
    walk = trial(PIG_WALK)
    assert walk.markers.first_time_s == pytest.approx(147 / 100)
    right_plate, left_plate = walk.force_plates
    assert right_plate.time_s[1] - right_plate.time_s[0] == pytest.approx(1e-3)
    assert right_plate.time_s[0] == pytest.approx(walk.markers.first_time_s)
    # The manifest's contact intervals: FP0 (here FP1) 2.553-3.140 s, FP1 3.054-3.650 s.
    for plate, (on, off) in ((right_plate, (2.553, 3.140)), (left_plate, (3.054, 3.650))):
        loaded = plate.time_s[plate.force_n[:, 2] > 20.0]
        assert loaded[0] == pytest.approx(on, abs=0.02)
        assert loaded[-1] == pytest.approx(off, abs=0.02)


@needs_data
@pytest.mark.parametrize("name", [PIG_WALK, RCH_WALK, FUNCTIONAL_WALK])
def test_centre_of_pressure_lies_on_its_plate(name):
    for plate in trial(name).force_plates:
        loaded = plate.force_n[:, 2] > 100.0
        if not loaded.any():
            continue
        low, high = plate.corners_m.min(axis=0), plate.corners_m.max(axis=0)
        centre = plate.centre_of_pressure_m[loaded]
        assert np.all(centre[:, :2] > low[:2] - 0.02) and np.all(centre[:, :2] < high[:2] + 0.02)
        assert np.all(np.abs(centre[:, 2] - low[2]) < 0.01)
        # The free moment is about the vertical, a few N m in walking.
        free_moment = plate.free_moment_nm[loaded]
        tilt = np.abs(free_moment[:, :2]) / (np.abs(free_moment[:, 2:]) + 1e-3)
        assert np.all(tilt < 0.01)  # along the plate normal; RCH plates tilt by ~0.2 deg
        assert 0.5 < np.max(np.abs(free_moment[:, 2])) < 20.0


@needs_data
@pytest.mark.parametrize("name", [PIG_WALK, RAJAGOPAL_WALK])
def test_plates_resampled_at_the_marker_frames_keep_impulse_and_centre(name):
    walk = trial(name)
    for plate in walk.force_plates:
        at_frames = resample_force_plate(plate, walk.markers.time_s)
        assert at_frames.force_n.shape == (walk.markers.n_frames, 3)
        inside = (walk.markers.time_s > plate.time_s[0] + 0.01) & (
            walk.markers.time_s < plate.time_s[-1] - 0.01
        )
        impulse = np.sum(plate.force_n[:, 2]) * (plate.time_s[1] - plate.time_s[0])
        resampled = np.sum(at_frames.force_n[inside, 2]) / walk.markers.rate_hz
        assert resampled == pytest.approx(impulse, rel=0.005)
        # Mid-stance the centre of pressure moves slowly: resampled = raw at that time.
        stance = np.flatnonzero(at_frames.force_n[:, 2] > 300.0)
        middle = stance[len(stance) // 2]
        raw = [
            np.interp(walk.markers.time_s[middle], plate.time_s, plate.centre_of_pressure_m[:, k])
            for k in range(2)
        ]
        np.testing.assert_allclose(at_frames.centre_of_pressure_m[middle, :2], raw, atol=0.005)


@needs_data
def test_static_trial_plates_carry_body_weight():
    static = trial(PIG_STATIC)
    total = sum(plate.force_n[:, 2] for plate in static.force_plates)
    assert np.mean(total) == pytest.approx(47.5 * 9.81, rel=0.05)


@needs_data
def test_opensim_ground_reactions_follow_their_foot():
    walk = trial(RAJAGOPAL_WALK)
    assert [(p.name, p.foot) for p in walk.force_plates] == [
        ("ground_r", Side.RIGHT),
        ("ground_l", Side.LEFT),
    ]
    markers = walk.markers
    for plate in walk.force_plates:
        prefix = "R" if plate.foot is Side.RIGHT else "L"
        foot = 0.5 * (markers[f"{prefix}HEE"] + markers[f"{prefix}TOE"])
        loaded = plate.force_n[:, 2] > 200.0
        at_marker_times = np.array(
            [
                np.interp(markers.time_s, plate.time_s, plate.centre_of_pressure_m[:, k])
                for k in range(3)
            ]
        ).T
        in_stance = np.interp(markers.time_s, plate.time_s, loaded.astype(float)) > 0.99
        distance = np.linalg.norm((at_marker_times - foot)[in_stance, :2], axis=1)
        assert in_stance.sum() > 20
        assert np.nanmax(distance) < 0.16
        assert np.nanmax(plate.force_n[:, 2]) > 1.0 * 9.81 * 50  # above body weight in walking


@needs_data
def test_sit_to_stand_plates_one_per_foot():
    sts = trial(STS)
    plates = {plate.name: plate for plate in sts.force_plates}
    assert set(plates) == {"ground_1", "ground_2", "ground_3"}
    # Plate 1 under the right foot, plate 2 under the left (MANIFEST); plate 3 unused.
    markers = sts.markers
    for name, prefix in (("ground_1", "R"), ("ground_2", "L")):
        lateral = np.nanmedian(plates[name].centre_of_pressure_m[:, 1])
        assert abs(lateral - np.nanmedian(markers[f"{prefix}HEE"][:, 1])) < 0.08
    assert np.all(plates["ground_3"].force_n == 0.0)
    feet = plates["ground_1"].force_n[:, 2] + plates["ground_2"].force_n[:, 2]
    pelvis = np.interp(plates["ground_1"].time_s, markers.time_s, pelvis_centre(markers)[:, 2])
    weight = 62.6 * 9.81
    assert np.median(feet[pelvis > 0.95]) == pytest.approx(weight, rel=0.15)  # standing
    assert np.median(feet[pelvis < 0.62]) < 0.2 * weight  # seated: the chair carries it


def test_storage_round_trip(tmp_path):
    time = np.linspace(0.0, 1.0, 101)
    columns = {"pelvis_tilt": np.sin(time), "knee_angle_r": 1e-7 * np.cos(3 * time) - 40.0}
    path = write_storage(tmp_path / "ik.mot", time, columns, in_degrees=True, name="ik")
    storage = read_storage(path)
    assert storage.name == "ik" and storage.in_degrees is True
    assert storage.header["nRows"] == "101" and storage.header["nColumns"] == "3"
    np.testing.assert_allclose(storage.time_s, time, rtol=1e-12)
    assert list(storage.columns) == list(columns)
    for label, values in columns.items():
        np.testing.assert_allclose(storage.columns[label], values, rtol=1e-11, atol=1e-14)
    with pytest.raises(InputError, match="values for 101 times"):
        write_storage(tmp_path / "bad.mot", time, {"a": time[:5]}, False, "bad")


def _write_trc(path: Path, labels, positions_mm, rate=100.0, time_step=None):
    n_frames = positions_mm.shape[0]
    step = 1.0 / rate if time_step is None else time_step
    lines = [
        "PathFileType\t4\t(X/Y/Z)\ttest.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{rate}\t{rate}\t{n_frames}\t{len(labels)}\tmm\t{rate}\t1\t{n_frames}",
        "Frame#\tTime\t" + "\t\t\t".join(labels),
        "\t\t" + "\t".join(f"{a}{i + 1}" for i in range(len(labels)) for a in "XYZ"),
        "",
    ]
    for k in range(n_frames):
        cells = ["" if np.isnan(v) else f"{v:.4f}" for v in positions_mm[k].ravel()]
        lines.append(f"{k + 1}\t{k * step:.5f}\t" + "\t".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def _standing_subject(n_frames=50, walk_speed=0.0):
    """Plug-in-Gait pelvis and feet of a subject facing file +x, Z up, in mm."""
    base = {
        "LASI": (100, 120, 950),
        "RASI": (100, -120, 950),
        "LPSI": (-60, 50, 980),
        "RPSI": (-60, -50, 980),
        "LHEE": (-50, 100, 40),
        "RHEE": (-50, -100, 40),
        "LTOE": (130, 110, 30),
        "RTOE": (130, -110, 30),
    }
    drift = walk_speed * 10.0 * np.arange(n_frames)  # mm per frame at 100 Hz
    positions = np.array([[np.add(p, (d, 0, 0)) for p in base.values()] for d in drift], float)
    return list(base), positions


def test_trc_user_map_prefixes_gaps_and_frame(tmp_path):
    labels, positions = _standing_subject()
    # A lab with Y up and the subject facing -X: p_file = (-x, z, y).
    file_positions = np.stack([-positions[..., 0], positions[..., 2], positions[..., 1]], -1)
    file_positions[10:13, 0, :] = np.nan  # a gap (empty fields)
    file_positions[20, 1, :] = 0.0  # a gap stored as zeros
    file_labels = [f"Subject:{label.lower()}" for label in labels]
    trc = _write_trc(tmp_path / "static.trc", file_labels, file_positions)
    mapping = tmp_path / "map.csv"
    mapping.write_text(
        "# file_label,humoc_label\nfile_label,humoc_label\n"
        + "".join(f"{label.lower()},{label}\n" for label in labels)
    )
    loaded = load_trial(trc, marker_map=mapping)
    assert loaded.markers.labels == tuple(labels)
    assert loaded.frame.up_axis == "+y" and loaded.frame.walking_axis == "-x"
    assert loaded.frame.length_unit == "mm"
    expected = positions / 1000.0
    expected[10:13, 0, :] = np.nan
    expected[20, 1, :] = np.nan
    np.testing.assert_allclose(loaded.markers.positions_m, expected, atol=1e-7)
    json_map = tmp_path / "map.json"
    json_map.write_text(json.dumps({label.lower(): label for label in labels}))
    assert load_trial(trc, marker_map=json_map).markers.labels == tuple(labels)


def test_synthetic_c3d_prefixes_zeros_events_subject_and_clock(tmp_path):
    labels, positions = _standing_subject(n_frames=20)
    # Lab: Z up, the subject faces -Y, its left is +X: p_file = (y, -x, z) of the internal p.
    file_positions = np.stack([positions[..., 1], -positions[..., 0], positions[..., 2]], -1)
    file_positions[7, 2, :] = 0.0  # LPSI missing in frame 7, stored as zeros
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = [f"Bob:{label}" for label in labels]
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points = np.ones((4, len(labels), 20))
    points[:3] = np.transpose(file_positions, (2, 1, 0))
    c3d["data"]["points"] = points
    c3d["header"]["points"]["first_frame"] = 50
    c3d.add_parameter("EVENT", "LABELS", ["Foot Strike", "Foot Off", "General"])
    c3d.add_parameter("EVENT", "CONTEXTS", ["Left", "Right", "General"])
    c3d.add_parameter("EVENT", "TIMES", np.array([[0.0, 1.0, 0.0], [0.6, 0.05, 0.6]]))
    c3d.add_parameter("PROCESSING", "Bodymass", [71.5])
    c3d.add_parameter("PROCESSING", "Height", [1.78])  # in metres here
    c3d.write(str(tmp_path / "synthetic.c3d"))
    loaded = load_trial(tmp_path / "synthetic.c3d")
    assert loaded.markers.labels == tuple(labels)
    assert loaded.frame.up_axis == "+z" and loaded.frame.walking_axis == "-y"
    assert loaded.markers.first_time_s == pytest.approx(0.5)
    expected = positions / 1000.0
    expected[7, 2, :] = np.nan
    np.testing.assert_allclose(loaded.markers.positions_m, expected, atol=1e-6)
    assert [(e.kind, e.side, round(e.time_s, 6)) for e in loaded.events] == [
        (EventKind.HEEL_STRIKE, Side.LEFT, 0.6),
        (EventKind.TOE_OFF, Side.RIGHT, 60.05),
    ]
    assert (loaded.mass_kg, loaded.height_m) == (pytest.approx(71.5), pytest.approx(1.78))


def test_marker_map_formats_and_model_output_names(tmp_path):
    assert strip_prefix("Subject01:LASI") == "LASI"
    pipeline = as_marker_map({"R.ASIS": "RASI"}, [])
    assert pipeline.rename("sub:R.ASIS") == "RASI" and pipeline.rename("X") == "X"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"a": "LASI", "b": "LASI"}))
    with pytest.raises(InputError, match="several file labels map to LASI"):
        load_marker_map(bad)
    three = tmp_path / "three.csv"
    three.write_text("a,b,c\n")
    with pytest.raises(InputError, match="2 columns|3 columns"):
        load_marker_map(three)
    assert (
        as_marker_map(
            None,
            ["R.ASIS", "L.ASIS", "R.Heel", "L.Heel", "R.Toe", "L.Toe", "R.Knee", "L.Knee", "S2"],
        ).name
        == "opensim_rajagopal"
    )
    for label in (
        "PELO",
        "LFEA",
        "RTOP",
        "HEDO",
        "CentreOfMassFloor",
        "LHipAngles",
        "RAbsAnkleAngle",
        "LNormalisedGRF",
        "Pelvis_GOMO",
        "LKneePower",
    ):
        assert is_model_output(label), label
    for label in ("LASI", "RHEE", "LTOE", "C7", "T10", "SACR", "LFHD", "RFIN", "LKNE"):
        assert not is_model_output(label), label


def test_walking_direction_from_displacement(tmp_path):
    labels, positions = _standing_subject(n_frames=120, walk_speed=1.2)
    # File: X left, Y backwards (the subject walks along -Y), Z up.
    file_positions = np.stack([positions[..., 1], -positions[..., 0], positions[..., 2]], -1)
    loaded = load_trial(_write_trc(tmp_path / "walk.trc", labels, file_positions))
    assert loaded.frame.walking_axis == "-y" and loaded.frame.up_axis == "+z"
    velocity = np.diff(pelvis_centre(loaded.markers)[:, 0]) * 100.0
    np.testing.assert_allclose(velocity, 1.2, atol=1e-6)


def test_input_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="not found") as error:
        load_trial(tmp_path / "absent.c3d")
    assert error.value.source.endswith("absent.c3d")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(InputError, match="unknown suffix"):
        load_trial(tmp_path / "notes.txt")
    (tmp_path / "text.c3d").write_text("hello\n")
    with pytest.raises(InputError, match="not a C3D file") as error:
        load_trial(tmp_path / "text.c3d")
    assert "text.c3d" in str(error.value)
    empty = ezc3d.c3d()
    empty["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    empty["data"]["points"] = np.zeros((4, 0, 10))
    empty.write(str(tmp_path / "empty.c3d"))
    with pytest.raises(InputError, match="no points"):
        load_trial(tmp_path / "empty.c3d")
    (tmp_path / "bad.trc").write_text("not a trc\n" * 10)
    with pytest.raises(InputError, match="PathFileType"):
        load_trial(tmp_path / "bad.trc")
    labels, positions = _standing_subject()
    skewed = _write_trc(tmp_path / "skewed.trc", labels, positions, rate=100.0, time_step=0.02)
    with pytest.raises(InputError, match="DataRate"):
        load_trial(skewed)
    write_storage(tmp_path / "f.mot", [0.0, 0.01], {"a": [1.0, 2.0]}, False, "f")
    with pytest.raises(InputError, match="no marker trajectories"):
        load_trial(tmp_path / "f.mot")


@needs_data
def test_truncated_c3d_is_an_input_error(tmp_path):
    whole = (DATA / PIG_WALK).read_bytes()
    for cut in (3000, len(whole) // 2, len(whole) - 512):  # parameters, data, last frames
        truncated = tmp_path / f"truncated_{cut}.c3d"
        truncated.write_bytes(whole[:cut])
        with pytest.raises(InputError, match=f"truncated_{cut}.c3d: file: truncated"):
            load_trial(truncated)
    garbled = tmp_path / "garbled.c3d"  # a C3D header, then the rest of the file reversed
    garbled.write_bytes(whole[:516] + bytes(reversed(whole[516:])))
    with pytest.raises(InputError, match="garbled.c3d: file: not a readable C3D file"):
        load_trial(garbled)


def _sine_markers(frequency_hz, n_frames=2000, rate=100.0, amplitude=0.1):
    time = np.arange(n_frames) / rate
    wave = amplitude * np.sin(2 * np.pi * frequency_hz * time)
    positions = np.stack([wave, 2 * wave, wave + 1.0], axis=-1)[:, None, :]
    return MarkerTrajectories(("M",), positions, rate, 0.5), positions


def test_fill_gaps_refills_short_gaps_only():
    markers, truth = _sine_markers(1.0, n_frames=300)
    holes = truth.copy()
    holes[100:110] = np.nan  # 0.10 s: filled
    holes[200:240] = np.nan  # 0.40 s: left
    holes[:3] = np.nan  # at the start: left (no extrapolation)
    filled = fill_gaps(MarkerTrajectories(("M",), holes, 100.0, 0.5), max_gap_s=0.1)
    # Spline error for a 1 Hz, 0.1 m sine over a 0.1 s gap: < 1e-4 m (measured 4e-5 m).
    np.testing.assert_allclose(filled.positions_m[100:110], truth[100:110], atol=1e-4)
    assert np.isnan(filled.positions_m[200:240]).all() and np.isnan(filled.positions_m[:3]).all()
    np.testing.assert_array_equal(filled.positions_m[110:200], truth[110:200])
    assert recorded_mask(filled)[:, 0].sum() == 300 - 40 - 3
    shorter = fill_gaps(MarkerTrajectories(("M",), holes, 100.0, 0.5), max_gap_s=0.09)
    assert np.isnan(shorter.positions_m[100:110]).all()


@pytest.mark.parametrize("frequency_hz", [1.0, 6.0, 12.0])
def test_low_pass_gain_is_minus_3_db_at_the_cutoff(frequency_hz):
    markers, truth = _sine_markers(frequency_hz)
    filtered = low_pass(markers, cutoff_hz=6.0, order=2).positions_m[500:1500, 0, 0]
    gain = np.sqrt(2.0 * np.mean(filtered**2)) / 0.1
    expected = zero_lag_gain(frequency_hz, 6.0, 100.0, 2)
    assert gain == pytest.approx(expected, rel=1e-6)
    if frequency_hz == 6.0:
        assert 20 * np.log10(gain) == pytest.approx(-3.0103, abs=1e-4)
    # Zero lag: away from the ends the output is the input scaled by the gain, no phase.
    np.testing.assert_allclose(filtered, expected * truth[500:1500, 0, 0], atol=1e-9)


def test_low_pass_keeps_gaps_and_filters_around_them():
    markers, truth = _sine_markers(1.0, n_frames=600)
    noisy = truth.copy()
    noisy[:, 0, 0] += 0.002 * np.sin(2 * np.pi * 30.0 * np.arange(600) / 100.0)
    noisy[250:300] = np.nan
    filtered = low_pass(MarkerTrajectories(("M",), noisy, 100.0, 0.5)).positions_m
    assert np.isnan(filtered[250:300]).all()
    inner = np.r_[50:200, 350:550]
    # 30 Hz ripple (2 mm) attenuated to zero_lag_gain(30) ~ 1e-3 of it; 1 Hz kept.
    np.testing.assert_allclose(filtered[inner, 0, 0], truth[inner, 0, 0], atol=5e-5)


@needs_data
def test_plate_events_of_the_plug_in_gait_walk_match_the_file():
    walk = trial(PIG_WALK)
    plates = detect_gait_events(walk, method="force_plate")
    assert [(e.kind, e.side) for e in plates] == [
        (EventKind.HEEL_STRIKE, Side.RIGHT),
        (EventKind.HEEL_STRIKE, Side.LEFT),
        (EventKind.TOE_OFF, Side.RIGHT),
        (EventKind.TOE_OFF, Side.LEFT),
    ]
    differences = [c.difference_s for c in compare_with_file_events(plates, walk.events)]
    assert all(d is not None and abs(d) <= 0.020 for d in differences)  # measured 11, 3, 4, 1 ms


@needs_data
def test_kinematic_events_of_the_plug_in_gait_walk():
    walk = trial(PIG_WALK)
    kinematic = detect_gait_events(walk, method="kinematics")
    comparisons = compare_with_file_events(kinematic, walk.events)
    strikes = [
        c.difference_s
        for c in comparisons
        if c.detected.kind is EventKind.HEEL_STRIKE and c.difference_s is not None
    ]
    offs = [
        c.difference_s
        for c in comparisons
        if c.detected.kind is EventKind.TOE_OFF and c.difference_s is not None
    ]
    # Zeni's heel strike comes early here (measured -31 to -74 ms), toe off close (-8..11 ms).
    assert len(strikes) == 6 and len(offs) == 5
    assert all(-0.085 < d < -0.02 for d in strikes)
    assert all(abs(d) < 0.02 for d in offs)
    # Right and left strikes alternate, one stride (about 1 s) apart.
    right = [
        e.time_s for e in kinematic if e.kind is EventKind.HEEL_STRIKE and e.side is Side.RIGHT
    ]
    assert np.allclose(np.diff(right), 1.02, atol=0.08)


@needs_data
@pytest.mark.parametrize(
    ("name", "n_plate_events", "median_ms", "max_ms"),
    [(RCH_WALK, 10, 3, 35), (FUNCTIONAL_WALK, 6, 8, 12)],
)
def test_plate_events_of_multi_stride_walks(name, n_plate_events, median_ms, max_ms):
    walk = trial(name)
    plates = detect_gait_events(walk, method="force_plate")
    assert len(plates) == n_plate_events
    differences = np.abs([c.difference_s for c in compare_with_file_events(plates, walk.events)])
    assert np.median(differences) <= median_ms / 1000 and differences.max() <= max_ms / 1000
    # "auto" keeps every plate event and adds kinematic ones for steps off the plates.
    combined = detect_gait_events(walk)
    assert set(plates) <= set(combined)
    assert len(combined) >= len(walk.events)


@needs_data
def test_sit_to_stand_plates_belong_to_the_feet_of_the_manifest():
    contacts = [c for c in plate_contacts(trial(STS)) if c.end_s - c.start_s > 1.0]
    assert len(contacts) >= 10
    for contact in contacts:
        assert contact.foot is (Side.RIGHT if contact.plate == "ground_1" else Side.LEFT)
    assert detect_gait_events(trial(STS), method="kinematics") == ()  # no walking
    assert detect_gait_events(trial(STS), method=EventMethod.KINEMATICS) == ()
    with pytest.raises(InputError) as error:
        detect_gait_events(trial(STS), method="plates")
    assert error.value.field == "method" and "'force_plate'" in error.value.fix
