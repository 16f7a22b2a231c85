"""What the force plates measure: the body mass from the stride impulse, clean strikes (a foot
wholly on its plate, alone), and plates that read a force while unloaded.

Every trial here is built by the test itself (in memory, or the synthetic C3D it writes)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from humoc.mocap import (
    ForcePlateRecord,
    MarkerTrajectories,
    Trial,
    load_trial,
    write_synthetic_trial,
)
from humoc.mocap.body_size import (
    mass_from_plates,
    mass_from_stride_impulse,
    mass_from_supported_frames,
    plate_stances,
)
from humoc.mocap.c3d import _zeroed
from humoc.mocap.events import detect_gait_events
from humoc.mocap.plate_geometry import check_strike, signed_distance_to_plate
from humoc.mocap.plates import unloaded_samples
from humoc.mocap.trial import Side
from humoc.studies.gait_reconstruction.validation import grf_validation, strike_checks

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
G = 9.81

#: A 0.6 m x 0.4 m plate centred on (1, 0), corners in C3D order (any winding).
PLATE = np.array([[1.3, 0.2, 0], [0.7, 0.2, 0], [0.7, -0.2, 0], [1.3, -0.2, 0]], float)


# ---------------------------------------------------------------- plate outline


def test_signed_distance_to_a_plate_inside_beyond_an_edge_and_beyond_a_corner():
    points = np.array(
        [
            [1.0, 0.0],  # centre: 0.2 m inside (nearest edges y = +-0.2)
            [1.25, 0.0],  # 0.05 m inside the x = 1.3 edge
            [1.4, 0.0],  # 0.1 m beyond the x = 1.3 edge
            [1.33, 0.24],  # beyond the corner (1.3, 0.2): 0.05 m (3-4-5)
            [np.nan, 0.0],
        ]
    )
    distance = signed_distance_to_plate(points, PLATE)
    np.testing.assert_allclose(distance[:4], [-0.2, -0.05, 0.1, 0.05], atol=1e-12)
    assert np.isnan(distance[4])
    # the winding order does not matter
    np.testing.assert_allclose(signed_distance_to_plate(points[:4], PLATE[::-1]), distance[:4])
    with pytest.raises(ValueError, match="corners"):
        signed_distance_to_plate(points, np.full((4, 3), np.nan))


def test_a_strike_is_clean_only_with_the_foot_inside_and_the_other_foot_away():
    n = 5
    heel = np.tile([0.85, 0.0, 0.0], (n, 1))
    toe = np.tile([1.05, 0.0, 0.0], (n, 1))
    away = {"heel": np.tile([0.2, 0.3, 0.0], (n, 1))}
    stance = np.ones(n, bool)
    clean = check_strike(PLATE, {"heel": heel, "toe": toe}, away, stance, "FP1")
    assert clean.clean and clean.checked and clean.reason is None
    assert clean.farthest_outside_m == pytest.approx(-0.15) and clean.farthest_point == "heel"
    # the toe 3 cm beyond the front edge in one frame: partly off, by how much
    off = toe.copy()
    off[2, 0] = 1.33
    partly = check_strike(PLATE, {"heel": heel, "toe": off}, away, stance, "FP1")
    assert not partly.clean
    assert partly.farthest_outside_m == pytest.approx(0.03) and partly.farthest_point == "toe"
    assert "toe lay 3.0 cm outside" in partly.reason and "FP1" in partly.reason
    # 1 cm beyond is within the margin
    off[2, 0] = 1.31
    assert check_strike(PLATE, {"heel": heel, "toe": off}, away, stance).clean
    # the other foot on the plate while in stance; not while in swing (passing over it)
    on = {"heel": np.tile([0.75, 0.1, 0.0], (n, 1))}
    shared = check_strike(PLATE, {"heel": heel}, on, stance, "FP1")
    assert not shared.clean and "other foot was on FP1" in shared.reason
    assert shared.other_foot_inside_m == pytest.approx(0.05)
    assert check_strike(PLATE, {"heel": heel}, on, np.zeros(n, bool)).clean
    # beyond the edge but on a neighbouring plate that reads nothing: no load is lost there
    neighbour = PLATE + [0.6, 0, 0]
    off[2, 0] = 1.4
    unloaded = [(neighbour, np.ones(n, bool))]
    excused = check_strike(PLATE, {"toe": off}, away, stance, unloaded_plates=unloaded)
    assert excused.clean and excused.on_unloaded_plate == 1
    loaded = [(neighbour, np.zeros(n, bool))]
    assert not check_strike(PLATE, {"toe": off}, away, stance, unloaded_plates=loaded).clean
    # no corners (a .mot's plates): not checked, not refused
    unknown = check_strike(np.full((4, 3), np.nan), {"toe": off}, away, stance)
    assert unknown.clean and not unknown.checked


# ---------------------------------------------------------------- stride impulse


def _walk(mass_kg, stride_s=1.1, speed=1.2, off_plate_m=0.0, duration_s=3.6):
    """A steady walk on three plates under the left, right and next left stance: feet fixed
    in stance, a cosine swing, and half-sine plate forces whose two stances together carry
    m g T (so the stride impulse must give ``mass_kg``). ``off_plate_m`` moves the right
    foot's plate sideways so that its toe lies that far beyond the plate's edge."""
    rate, analog = 100.0, 1000.0
    t = np.arange(int(duration_s * rate)) / rate
    stance = 0.6 * stride_s
    first = {"L": 0.3, "R": 0.3 + stride_s / 2}
    labels, positions = [], []
    pelvis_x = speed * t
    for name, (dx, dy, z) in {
        "LASI": (0.1, 0.12, 0.95),
        "RASI": (0.1, -0.12, 0.95),
        "LPSI": (-0.1, 0.05, 0.98),
        "RPSI": (-0.1, -0.05, 0.98),
    }.items():
        labels.append(name)
        positions.append(np.column_stack([pelvis_x + dx, np.full_like(t, dy), np.full_like(t, z)]))
    feet = {}
    for side, y in (("L", 0.1), ("R", -0.1)):
        k = np.floor((t - first[side]) / stride_s)
        strike = first[side] + k * stride_s
        place = speed * strike + 0.3
        phase = t - strike
        swing = np.clip((phase - stance) / (stride_s - stance), 0.0, 1.0)
        x = place + speed * stride_s * 0.5 * (1 - np.cos(np.pi * swing))
        lift = 0.08 * np.sin(np.pi * swing)
        feet[side] = (strike, place)
        for name, dx, z in (("HEE", 0.0, 0.03), ("TOE", 0.18, 0.02)):
            labels.append(f"{side}{name}")
            positions.append(np.column_stack([x + dx, np.full_like(t, y), z + lift]))
    markers = MarkerTrajectories(tuple(labels), np.stack(positions, axis=1), rate, 0.0)
    ta = np.arange(int(duration_s * analog)) / analog
    amplitude = mass_kg * G * stride_s * np.pi / (4 * stance)  # each stance m g T / 2
    plates = []
    for number, (side, k) in enumerate((("L", 0), ("R", 0), ("L", 1))):
        start = first[side] + k * stride_s
        centre_x = speed * start + 0.3 + 0.09
        foot_y = 0.1 if side == "L" else -0.1
        y = foot_y  # the plate's centre line; the right foot's edge moved off_plate_m past it
        if side == "R" and off_plate_m:
            y = foot_y + off_plate_m + 0.2
        corners = np.array([[centre_x + 0.3, y + 0.2 * s, 0] for s in (1, -1)], float)
        corners = np.vstack([corners, corners[::-1] - [0.6, 0, 0]])
        on = (ta >= start) & (ta <= start + stance)
        force = np.zeros((ta.size, 3))
        force[on, 2] = amplitude * np.sin(np.pi * (ta[on] - start) / stance)
        cop = np.full((ta.size, 3), np.nan)
        cop[on] = [centre_x, foot_y, 0.0]
        plates.append(
            ForcePlateRecord(
                f"FP{number + 1}", ta, force, cop, np.zeros((ta.size, 3)), corners, None
            )
        )
    return Trial("walk.c3d", markers, tuple(plates))


def test_the_stride_impulse_of_a_steady_walk_gives_the_mass_its_plates_integrate_to():
    trial = _walk(65.0)
    estimate = mass_from_plates(trial)
    assert estimate.method.startswith("stride impulse")
    assert estimate.value == pytest.approx(65.0, rel=0.003)
    assert estimate.spread < 0.01 * 65.0
    assert len([d for d in estimate.details if d.endswith("N s")]) == 3
    assert any("stride 1.100 s" in d for d in estimate.details)
    assert estimate.to_dict()["details"] == list(estimate.details)


def test_a_foot_partly_off_its_plate_is_not_weighed_and_says_how_far_off():
    trial = _walk(65.0, off_plate_m=0.04)
    stances = plate_stances(trial, detect_gait_events(trial))
    right = [s for s in stances if s.foot.value == "right"]
    assert len(stances) == 3 and len(right) == 1
    assert right[0].check.farthest_outside_m == pytest.approx(0.04, abs=1e-6)
    assert "lay 4.0 cm outside" in right[0].reason
    assert all(s.reason is None for s in stances if s.foot.value == "left")
    # two clean stances of one foot make no pair: the walk's other estimate takes over
    assert mass_from_stride_impulse(trial) is None
    fallback = mass_from_plates(trial)
    assert not fallback.method.startswith("stride impulse")
    assert "lay 4.0 cm outside" in fallback.details[0]  # says why the stride impulse was not used


def test_stances_while_the_pelvis_stays_put_are_not_weighed_as_a_stride():
    """The same plate forces with the pelvis standing still (a sit-to-stand, stepping on the
    spot): no stride, so no stride impulse."""
    trial = _walk(65.0)
    positions = trial.markers.positions_m.copy()
    positions[:, :4, 0] = positions[:1, :4, 0]  # the four pelvis markers
    still = dataclasses.replace(
        trial, markers=dataclasses.replace(trial.markers, positions_m=positions)
    )
    assert mass_from_stride_impulse(trial) is not None
    assert mass_from_stride_impulse(still) is None


def test_plate_supported_frames_whose_masses_scatter_give_no_mass():
    """A pelvis whose vertical motion does not follow the plates' force (here shaken at 3 Hz,
    0.1 m: 35 m/s^2) is no stand-in for the centre of mass: no mass rather than a wrong one."""
    trial = _walk(65.0)
    positions = trial.markers.positions_m.copy()
    positions[:, :4, 2] += 0.1 * np.sin(2 * np.pi * 3.0 * trial.markers.time_s)[:, None]
    shaken = dataclasses.replace(
        trial, markers=dataclasses.replace(trial.markers, positions_m=positions)
    )
    assert mass_from_supported_frames(shaken) is None


def test_the_synthetic_walk_weighs_its_generating_mass_by_the_stride_impulse(tmp_path):
    walk = load_trial(write_synthetic_trial(tmp_path)["walk"])
    estimate = mass_from_stride_impulse(walk)
    assert estimate.value == pytest.approx(walk.mass_kg, rel=0.002)


# ---------------------------------------------------------------- zero offsets


def test_the_unloaded_samples_of_a_plate_with_a_zero_offset():
    rate = 1000.0
    rng = np.random.default_rng(3)
    vertical = -70.0 + 0.5 * rng.standard_normal(3000)
    vertical[1000:1600] += 600 * np.sin(np.pi * np.arange(600) / 600)
    mask = unloaded_samples(vertical, rate)
    assert mask is not None and not mask[1000:1600].any() and mask[:950].all()
    assert np.mean(vertical[mask]) == pytest.approx(-70.0, abs=0.1)
    # a subject standing on the plate throughout is a load, not an offset
    assert unloaded_samples(600 + 0.5 * rng.standard_normal(3000), rate) is None


def test_removing_a_zero_offset_recovers_the_wrench_and_its_centre_of_pressure():
    """A known wrench (force at a centre of pressure with a free moment) plus a constant
    offset on every channel: removing the offset measured on the unloaded samples gives the
    force, centre of pressure and free moment back."""
    n = 200
    corners = PLATE
    centre = corners.mean(axis=0)
    force = np.zeros((n, 3))
    force[100:, :] = [30.0, -12.0, 650.0]
    cop = np.tile([1.1, -0.05, 0.0], (n, 1))
    free = np.zeros((n, 3))
    free[100:, 2] = 2.5
    moment = np.cross(cop - centre, force) + free  # about the plate centre
    offset_force, offset_moment = np.array([4.0, -3.0, -70.0]), np.array([5.0, -8.0, 1.5])
    unloaded = np.zeros(n, bool)
    unloaded[:100] = True
    got_force, got_cop, got_free = _zeroed(
        force + offset_force, moment + offset_moment, corners, unloaded
    )
    np.testing.assert_allclose(got_force, force, atol=1e-9)
    np.testing.assert_allclose(got_cop[100:], cop[100:], atol=1e-9)
    np.testing.assert_allclose(got_free[100:, 2], 2.5, atol=1e-9)


needs_data = pytest.mark.skipif(not DATA.is_dir(), reason=f"recordings not found at {DATA}")


@needs_data
def test_the_codamotion_plates_zero_offsets_are_removed_and_named():
    trial = load_trial(DATA / "labs/c3dorg_codamotion_gaitwands.c3d")
    assert any("FP3 reads -70.8 N vertical" in note for note in trial.notes)
    for plate in trial.force_plates:
        assert abs(np.median(plate.force_n[:, 2])) < 1.0, plate.name


# ---------------------------------------------------------------- the reconstruction's feet

POINTS = ("heel_right", "meta5_right", "hallux_right", "heel_left", "meta5_left", "hallux_left")


class _Positions:
    """Stands in for the CasADi ``marker_positions`` function: q -> the points of
    :data:`POINTS`, which the fake study stores per frame (q is the frame index)."""

    def __init__(self, points):
        self.points = points  # (n, n_points, 3)

    def map(self, n):
        def evaluate(q_columns):
            frames = np.asarray(q_columns, dtype=int).ravel()
            return np.transpose(self.points[frames], (2, 0, 1)).reshape(3, -1)

        return evaluate


def _study(hallux_off_m=0.0, left_on_plate=False):
    """One second at 100 Hz: the right foot flat on FP1 (heel 0.8, hallux 1.05 m along x) while
    FP1 is loaded (0.2-0.8 s); the left foot swings over FP1 fast and low at 0.3-0.4 s, or,
    with ``left_on_plate``, stands on FP1's corner from 0.6 s."""
    t = np.arange(100) / 100.0
    points = np.zeros((t.size, len(POINTS), 3))
    points[:, 0] = [0.8, 0.0, 0.0]
    points[:, 1] = [0.98, -0.04, 0.0]
    points[:, 2] = [1.05 + (0.15 + hallux_off_m if hallux_off_m else 0.0), 0.02, 0.0]
    left_x = np.interp(t, [0.0, 0.3, 0.4, 1.0], [0.2, 0.5, 1.5, 1.8])  # 10 m/s over FP1
    for k, dx in ((3, 0.0), (4, 0.18), (5, 0.25)):
        points[:, k] = np.column_stack([left_x + dx, np.full_like(t, 0.15), 0.01 + 0 * t])
    if left_on_plate:
        points[60:, 3:, :] = [1.15, 0.15, 0.0]
    corners = np.array([[1.2, 0.2, 0], [0.7, 0.2, 0], [0.7, -0.2, 0], [1.2, -0.2, 0]])
    force = np.zeros((t.size, 3))
    loaded = (t >= 0.2) & (t <= 0.8)
    force[loaded, 2] = 700 * np.sin(np.pi * (t[loaded] - 0.2) / 0.6) + 30
    cop = np.full((t.size, 3), np.nan)
    cop[loaded] = [0.95, 0.0, 0.0]
    plate = ForcePlateRecord("FP1", t, force, cop, np.zeros_like(force), corners, None)
    functions = SimpleNamespace(marker_positions=_Positions(points), point_index=POINTS.index)
    tree = SimpleNamespace(
        contact_points=tuple(SimpleNamespace(name=name) for name in POINTS),
        gravity_m_s2=9.81,
        total_mass_kg=70.0,
    )
    study = SimpleNamespace(
        functions=functions,
        model=SimpleNamespace(tree=tree),
        ik_time_s=t,
        ik_q=np.arange(t.size, dtype=float)[:, None],
    )
    model_force = {side: np.zeros((t.size, 3)) for side in (Side.LEFT, Side.RIGHT)}
    model_force[Side.RIGHT][:, 2] = 0.95 * force[:, 2]
    result = SimpleNamespace(
        study=study,
        time_s=t,
        foot_forces_n=lambda: model_force,
        foot_centre_of_pressure_m=lambda: {s: np.full((t.size, 3), np.nan) for s in model_force},
    )
    return result, (plate,)


def test_a_clean_strike_is_compared_and_a_swinging_foot_over_the_plate_does_not_spoil_it():
    result, plates = _study()
    validation = grf_validation(result, plates)
    right = validation["feet"]["right"]
    assert right["available"] and right["nodes"] == 61
    (strike,) = right["strikes"]
    assert strike["clean"] and strike["plate"] == "FP1"
    assert strike["farthest_outside_m"] == pytest.approx(-0.1)  # the heel, 0.1 m inside
    # the left foot passes over FP1 only in swing (fast): where it touches it is 30 cm beyond
    assert strike["other_foot_inside_m"] == pytest.approx(-0.305)
    assert validation["vertical_r"]["right"] == pytest.approx(1.0)
    assert validation["feet"]["left"]["available"] is False


def test_a_foot_partly_off_its_plate_is_reported_not_covered_with_how_far_off():
    result, plates = _study(hallux_off_m=0.03)
    validation = grf_validation(result, plates)
    right = validation["feet"]["right"]
    assert not right["available"] and "right" not in validation["vertical_r"]
    assert right["reason"].startswith("no clean strike: foot partly off FP1")
    assert "hallux_right lay 3.0 cm outside" in right["reason"]
    assert right["strikes"][0]["farthest_outside_m"] == pytest.approx(0.03)
    assert right["z_if_counted"]["r"] == pytest.approx(1.0)  # what it would have scored


def test_the_other_foot_standing_on_the_plate_makes_the_strike_unclean():
    result, plates = _study(left_on_plate=True)
    strikes = strike_checks(result.study, plates, {"FP1": Side.RIGHT}, 0.0, 1.0)
    assert len(strikes) == 1 and not strikes[0]["clean"]
    assert "other foot was on FP1" in strikes[0]["reason"]
    assert strikes[0]["other_foot_inside_m"] == pytest.approx(0.05)
