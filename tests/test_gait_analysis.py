"""Stability and gait analysis of the Plug-in-Gait recording, and of the same recording with
parts of its data removed."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from humoc.mocap import EventKind, Side, load_trial
from humoc.stability.analysis import analyze_motion, motion_from_trial
from humoc.stability.gait import PendulumBase

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"
PIG = DATA / "btk_PiG_Motion-FlatFoot-Full.c3d"

pytestmark = pytest.mark.skipif(not PIG.is_file(), reason=f"recording not found: {PIG}")

#: Bands for unimpaired adults walking at self-selected speed, wide enough for a 1.5 m subject:
#: speed 1.0-1.6 m/s and step length 0.5-0.8 m (Oberg, Karsznia and Oberg 1993, J Rehabil Res
#: Dev 30:210, normal speed of 10-79 year olds); stance about 60 % of the cycle and double
#: support about 10 % (Perry and Burnfield 2010, Gait Analysis, ch. 1), i.e. 0.05-0.16 s per
#: step at 0.4-0.65 s steps (cadence 90-150 steps/min); step width 0.03-0.2 m.
PUBLISHED = {
    "step_length_m": (0.45, 0.80),
    "step_width_m": (0.03, 0.20),
    "step_duration_s": (0.40, 0.65),
    "double_support_s": (0.05, 0.16),
    "stance_fraction": (0.55, 0.67),
}


@pytest.fixture(scope="module")
def trial():
    return load_trial(PIG)


@pytest.fixture(scope="module")
def analysis(trial):
    return analyze_motion(motion_from_trial(trial))


def _times(trial, kind, side):
    return sorted(e.time_s for e in trial.events if e.kind is kind and e.side is side)


def test_gait_parameters_follow_the_file_events_and_published_ranges(trial, analysis):
    gait = analysis.gait
    assert gait.gait_velocity_m_s == pytest.approx(1.16, abs=0.03)
    strikes = sorted((e.time_s, e.side) for e in trial.events if e.kind is EventKind.HEEL_STRIKE)
    assert len(gait.steps) == len(strikes) - 1 == 6
    for record, (t0, _), (t1, side) in zip(gait.steps, strikes[:-1], strikes[1:], strict=True):
        step = record.step
        assert (step.start_s, step.heel_strike_s, step.side) == (t0, t1, side)
        toe_off = [t for t in _times(trial, EventKind.TOE_OFF, side) if t0 < t < t1]
        if not toe_off:  # the file has no toe off before the first left heel strike
            assert step.toe_off_s is None and step.double_support_s is None
            continue
        assert step.double_support_s == pytest.approx(toe_off[0] - t0)
        assert step.single_support_s == pytest.approx(t1 - toe_off[0])
        assert record.front_foot_outreach_m + record.rear_foot_outreach_m == pytest.approx(
            record.length_m, abs=1e-12
        )
        # the heel-strike heel lies in front of the COM, the rear heel behind it
        assert record.front_foot_outreach_m > 0 and record.rear_foot_outreach_m > 0
    for side in (Side.LEFT, Side.RIGHT):
        values = gait.per_side[side]
        for key, (low, high) in PUBLISHED.items():
            assert low <= values[key] <= high, (side, key, values[key])
        assert values["stance_fraction"] + values["swing_fraction"] == pytest.approx(1.0)
    # the COM speed agrees with the pelvis markers' progression over the same span
    time = trial.markers.time_s
    pelvis = np.mean([trial.markers[m] for m in ("LASI", "RASI", "LPSI", "RPSI")], axis=0)
    t0, t1 = strikes[1][0], strikes[-1][0]
    speed = (np.interp(t1, time, pelvis[:, 0]) - np.interp(t0, time, pelvis[:, 0])) / (t1 - t0)
    assert gait.gait_velocity_m_s == pytest.approx(speed, rel=0.02)


def test_plates_cop_and_cmp_of_the_recording(trial, analysis):
    assert analysis.plate_assignment == {"FP1": "right", "FP2": "left"}
    t = analysis.time_s
    cop = analysis.centre_of_pressure_m
    known = np.isfinite(cop[:, 0])
    # both feet on plates only from the right heel strike on FP1 to the left toe off on FP2
    assert t[known].min() >= 2.54 and t[known].max() <= 3.67
    assert not known[np.searchsorted(t, 2.30)]  # left foot in stance, on no plate
    k = np.searchsorted(t, 2.90)  # right single support on FP1
    assert known[k]
    heel, toe = trial.markers["RHEE"][k], trial.markers["RTOE"][k]
    assert heel[0] - 0.03 < cop[k, 0] < toe[0] + 0.08
    assert abs(cop[k, 1] - 0.5 * (heel[1] + toe[1])) < 0.06
    # vertical ground reaction ~ body weight in single support (within 25 %)
    weight = trial.mass_kg * 9.81
    assert analysis.ground_reaction_force_n[k, 2] == pytest.approx(weight, rel=0.25)
    # the CMP stays near the CoP in unimpaired walking (small whole-body angular momentum;
    # Herr and Popovic 2008, J Exp Biol 211:467): laterally it averages out, while forward it
    # sits ~6 cm ahead, as far as the file's CentreOfMass lies ahead of the pelvis markers
    offset = analysis.centroidal_moment_pivot_m[known, :2] - cop[known, :2]
    assert np.median(np.linalg.norm(offset, axis=1)) < 0.10
    assert abs(offset[:, 1].mean()) < 0.01
    assert offset[:, 0].mean() == pytest.approx(analysis.com_comparison.mean_m[0], abs=0.02)


def test_capture_point_and_residual_orbital_energy_around_heel_strikes(analysis):
    gait = analysis.gait
    assert len(analysis.heel_strikes) == 6
    for hs, record in zip(analysis.heel_strikes, gait.steps, strict=True):
        assert hs.heel_strike_s == record.step.heel_strike_s
        front_heel_x = hs.gcom_m[0] + record.front_foot_outreach_m
        # the ICaP before heel strike lies ahead of the front heel, about under the forefoot
        assert 0.05 < hs.capture_point_before_m[0] - front_heel_x < 0.35
        # eq. (5.3) at one instant: the jump is the outreach difference alone
        omega2 = 9.81 / np.interp(hs.heel_strike_s, analysis.time_s, analysis.com_m[:, 2])
        expected = (
            -0.5 * omega2 * (record.front_foot_outreach_m**2 - record.rear_foot_outreach_m**2)
        )
        assert hs.loss[0] == pytest.approx(expected, rel=1e-6)
    assert "zero_moment_point" in analysis.unavailable
    mos = analysis.margin_of_stability_m
    assert np.isfinite(mos).sum() > 200


def test_missing_force_plates_com_events_and_markers_are_reported(trial, analysis):
    no_plates = analyze_motion(motion_from_trial(replace(trial, force_plates=())))
    assert "force plates" in no_plates.unavailable["centre_of_pressure"]
    assert no_plates.centre_of_pressure_m is None and no_plates.centroidal_moment_pivot_m is None
    assert no_plates.gait.per_side == analysis.gait.per_side
    np.testing.assert_allclose(no_plates.capture_point_m, analysis.capture_point_m)

    pelvis_only = analyze_motion(motion_from_trial(replace(trial, model_outputs={})))
    assert "pelvis" in pelvis_only.com_source and "com_comparison" in pelvis_only.unavailable
    assert pelvis_only.gait.gait_velocity_m_s == pytest.approx(1.16, abs=0.03)
    no_com = analyze_motion(
        motion_from_trial(replace(trial, model_outputs={}), pelvis_com_fallback=False)
    )
    for name in ("capture_point", "orbital_energy", "com_comparison"):
        assert "COM" in no_com.unavailable[name]
    assert no_com.capture_point_m is None and no_com.heel_strikes == ()
    left = no_com.gait.per_side[Side.LEFT]
    assert left["step_length_m"] == analysis.gait.per_side[Side.LEFT]["step_length_m"]
    assert np.isnan(left["front_foot_outreach_m"]) and np.isnan(no_com.gait.gait_velocity_m_s)
    assert no_com.centre_of_pressure_m is not None  # the plates still give the CoP

    detected = analyze_motion(motion_from_trial(replace(trial, events=())))
    assert any("detected" in note for note in detected.notes)
    assert detected.gait.gait_velocity_m_s == pytest.approx(1.16, abs=0.03)
    no_events = analyze_motion(motion_from_trial(replace(trial, events=()), detect_events=False))
    assert "events" in no_events.unavailable["gait_parameters"]
    assert no_events.gait is None and no_events.capture_point_m is not None

    labels = tuple("XHEE" if name == "LHEE" else name for name in trial.markers.labels)
    markers = replace(trial.markers, labels=labels)
    no_heel = analyze_motion(motion_from_trial(replace(trial, markers=markers)))
    assert "left" in no_heel.unavailable["gait_parameters"]
    assert "footprints_left" in no_heel.unavailable


def test_cop_pendulum_bases_use_the_plates_where_they_carry_the_foot(trial):
    analysis = analyze_motion(
        motion_from_trial(trial), pendulum_base=PendulumBase.CENTRE_OF_PRESSURE
    )
    by_time = {round(hs.heel_strike_s, 2): hs for hs in analysis.heel_strikes}
    # left heel strike at 3.05 s: the right foot (rear) is on FP1, the left (front) on FP2
    hs = by_time[3.05]
    assert hs.base_sources == ("force plate", "force plate")
    t = trial.markers.time_s
    for side, base in ((Side.RIGHT, hs.base_before_m), (Side.LEFT, hs.base_after_m)):
        prefix = "R" if side is Side.RIGHT else "L"
        heel = [np.interp(3.05, t, trial.markers[prefix + "HEE"][:, i]) for i in range(2)]
        toe = [np.interp(3.05, t, trial.markers[prefix + "TOE"][:, i]) for i in range(2)]
        assert heel[0] - 0.05 < base[0] < toe[0] + 0.08, side
        assert abs(base[1] - 0.5 * (heel[1] + toe[1])) < 0.07, side
    # the rear foot's CoP is under its forefoot at the heel strike: nearer the toe than the heel
    rear_heel_x = np.interp(3.05, t, trial.markers["RHEE"][:, 0])
    rear_toe_x = np.interp(3.05, t, trial.markers["RTOE"][:, 0])
    assert abs(hs.base_before_m[0] - rear_toe_x) < abs(hs.base_before_m[0] - rear_heel_x)
    # feet on no plate get the marker estimate
    assert by_time[2.02].base_sources == ("markers", "markers")
