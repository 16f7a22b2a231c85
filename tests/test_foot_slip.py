"""How far the IK moves the contact points the reconstruction holds still (foot_slip), and
the heel-strike point fitted behind the heel (heel_contact) and kinematic heel strikes moved
to the IK touchdown (ik_timing), on synthetic motions of the gait model whose answer is
known."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from humoc.anthropometry import Subject
from humoc.cli.reconstruct import add_parser, settings_from
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import EventKind, GaitEvent, Side
from humoc.model import build_gait_model
from humoc.studies.gait_reconstruction import ReconstructionSettings
from humoc.studies.gait_reconstruction.foot_slip import (
    contact_slip,
    contact_spans,
    slip_line,
    slip_summary,
)
from humoc.studies.gait_reconstruction.heel_contact import (
    HEEL_STRIKE_X_RANGE_M,
    fit_heel_strike_points,
    still_point_along,
)
from humoc.studies.gait_reconstruction.ik_timing import ik_touchdowns
from humoc.studies.gait_reconstruction.stages import Stage, StageSpec

R, L = Side.RIGHT, Side.LEFT
MODEL = build_gait_model(Subject("female", 1.7, 60.0))
FUNCTIONS = ModelFunctions(MODEL)
DOFS = [d.name for d in MODEL.tree.dofs]
FOOT = ("heel", "hallux", "meta5")


def _stage(name, support, start, end):
    spec = StageSpec(name, {}, False, "a", "b")
    return Stage(spec, support, start, end, start, end, 2)


def _pelvis(axis: str) -> int:
    return next(
        i
        for i, d in enumerate(MODEL.tree.dofs)
        if d.kind == "translation" and d.name.lower().endswith(axis)
    )


STAGES = (
    _stage("right_flat", {R: "flat"}, 0.0, 0.2),
    _stage("right_flat_left_heel", {R: "flat", L: "heel"}, 0.2, 0.3),
    _stage("left_heel", {L: "heel"}, 0.3, 0.4),
)


def test_spans_join_the_stages_a_point_stays_in_contact():
    """The right foot's points stay in contact over the first two stages (one span each), the
    left heel over the last two; axes are the union over the span's stages."""
    spans = {(p, tuple(s.name for s in run)): axes for p, run, axes in contact_spans(STAGES)}
    assert spans == {
        ("heel_right", ("right_flat", "right_flat_left_heel")): "xyz",
        ("hallux_right", ("right_flat", "right_flat_left_heel")): "yz",
        ("meta5_right", ("right_flat", "right_flat_left_heel")): "z",
        ("heel_left", ("right_flat_left_heel", "left_heel")): "xyz",
    }


def test_a_foot_sliding_a_known_amount():
    """The whole body carried 3 cm forward, 1 cm sideways and 0.5 cm up over the span, every
    joint angle constant: each point moves by exactly that along its constrained axes, and
    not at all along the free ones (the hallux's x, Meta5's x and y)."""
    t = np.linspace(0.0, 0.4, 41)
    q = np.zeros((t.size, MODEL.nq))
    q[:, _pelvis("z")] = 0.9
    shift = np.array([0.03, 0.01, 0.005])
    for axis, amount in zip("xyz", shift, strict=True):
        q[:, _pelvis(axis)] += amount * t / t[-1]
    spans = {s.point: s for s in contact_slip(FUNCTIONS, t, q, STAGES)}
    heel = spans["heel_right"]
    assert heel.frames == 31  # 0.0-0.3 s at 10 ms
    moved = shift * 0.3 / 0.4  # the right foot's span ends at 0.3 s
    assert heel.excursion_m == pytest.approx(dict(zip("xyz", moved, strict=True)), abs=1e-9)
    assert heel.horizontal_m == pytest.approx(np.hypot(*moved[:2]), abs=1e-9)
    assert heel.vertical_m == pytest.approx(moved[2], abs=1e-9)
    assert spans["hallux_right"].horizontal_m == pytest.approx(moved[1], abs=1e-9)  # y alone
    assert spans["meta5_right"].horizontal_m == 0.0
    assert spans["meta5_right"].vertical_m == pytest.approx(moved[2], abs=1e-9)
    left = spans["heel_left"]  # 0.2-0.4 s
    assert left.horizontal_m == pytest.approx(np.hypot(*(shift[:2] * 0.2 / 0.4)), abs=1e-9)
    summary = slip_summary(list(spans.values()))
    assert summary["worst_horizontal_m"] == pytest.approx(np.hypot(*moved[:2]), abs=1e-9)
    still = contact_slip(FUNCTIONS, t, np.repeat(q[:1], t.size, axis=0), STAGES)
    assert max(s.horizontal_m + s.vertical_m for s in still) == 0.0


def _rotation_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_still_point_along_the_foot():
    """A body turning about a point on its x axis through ``base`` (in two windows, placed
    elsewhere in each) gives that point's x exactly; 1 mm jitter moves it by under 3 mm."""
    base = np.array([0.0, 0.02, -0.06])
    pivot = base + np.array([-0.045, 0.0, 0.0])
    places = np.array([[0.3, 0.1, 0.0], [1.5, -0.1, 0.0]])
    rotations, origins, windows = [], [], []
    for w, place in enumerate(places):
        for angle in np.linspace(-0.35, 0.0, 15):
            rotation = _rotation_y(angle)
            rotations.append(rotation)
            origins.append(place - rotation @ pivot)
            windows.append(w)
    rotations, origins, windows = np.array(rotations), np.array(origins), np.array(windows)
    x, fitted = still_point_along(rotations, origins, windows, base)
    assert x == pytest.approx(-0.045, abs=1e-9)
    np.testing.assert_allclose(fitted, places, atol=1e-9)
    rng = np.random.default_rng(5)
    jittered = origins + rng.normal(0, 0.001, origins.shape)
    x, _ = still_point_along(rotations, jittered, windows, base)
    assert abs(x + 0.045) < 0.003


def _rolling_heel(offset_m: float):
    """IK of a right foot lowering from 20 deg dorsiflexion about the point ``offset_m``
    behind its heel point, which stays on the floor: the ankle angle changes and the pelvis
    translation keeps that point still."""
    heel = next(p for p in MODEL.tree.contact_points if p.name == "heel_right")
    segments = [s.name for s in MODEL.tree.segments]
    foot = segments.index(heel.segment)
    pivot = np.array(heel.position) + np.array([offset_m, 0.0, 0.0])
    ankle = DOFS.index("ankle_right_rotY")
    t = np.linspace(0.0, 0.1, 11)
    q = np.zeros((t.size, MODEL.nq))
    q[:, _pelvis("z")] = 0.9
    q[:, ankle] = np.linspace(np.radians(-20.0), 0.0, t.size)
    place = None
    for k in range(t.size):
        frame = np.asarray(FUNCTIONS.segment_frames(q[k])).reshape(len(segments), 4, 4)[foot]
        world = frame[:3, :3] @ pivot + frame[:3, 3]
        place = world if place is None else place
        q[k, [_pelvis(a) for a in "xyz"]] -= world - place
    return t, q


def test_heel_strike_point_behind_the_heel():
    """A foot rolling about the point 4 cm behind its heel point: the fitted heel-strike
    point is there (the heel point itself moves more than a centimetre meanwhile); 9 cm
    behind is clipped to the back of the calcaneus; a foot without frames in its windows
    keeps the heel point."""
    t, q = _rolling_heel(-0.04)
    model, report = fit_heel_strike_points(MODEL, q, t, {R: [(0.0, 0.1)], L: [(5.0, 6.0)]})
    fit = report["heelstrike_right"]
    assert fit["offset_from_heel_m"] == pytest.approx(-0.04, abs=1e-6)
    assert fit["moves_m"] < 1e-6 < 0.01 < fit["heel_moves_m"]
    assert not fit["clipped"] and fit["frames"] == 11
    points = {p.name: p for p in model.tree.contact_points}
    assert points["heelstrike_right"].segment == points["heel_right"].segment
    assert report["heelstrike_left"]["frames"] == 0
    assert points["heelstrike_left"].position == points["heel_left"].position
    t, q = _rolling_heel(-0.09)
    _, report = fit_heel_strike_points(MODEL, q, t, {R: [(0.0, 0.1)]})
    assert report["heelstrike_right"]["clipped"]
    assert report["heelstrike_right"]["offset_from_heel_m"] == HEEL_STRIKE_X_RANGE_M[0]


def test_heel_contact_option_is_checked():
    assert ReconstructionSettings(heel_contact="fitted").heel_contact == "fitted"
    with pytest.raises(InputError, match="heel contact"):
        ReconstructionSettings(heel_contact="toes")


def test_kinematic_heel_strike_moved_to_the_ik_touchdown():
    """The right foot's lowest contact point comes down at 0.5 m/s from 5.2 cm and reaches
    1 cm at 0.084 s (frame 0.09 s at 10 ms): a kinematic heel strike at 0.04 s moves there
    (source "ik"), a plate heel strike and a toe off stay, and a kinematic heel strike with
    no touchdown within 0.15 s (the left foot, which stays up) stays."""
    t = np.linspace(0.0, 0.3, 31)
    q = np.zeros((t.size, MODEL.nq))
    positions = np.asarray(FUNCTIONS.marker_positions(q[0])).reshape(3, -1)
    lowest = min(positions[2, FUNCTIONS.point_index(f"{p}_right")] for p in FOOT)
    q[:, _pelvis("z")] = 0.052 - 0.5 * t - lowest
    q[:, DOFS.index("hip_left_rotY")] = np.radians(-30.0)  # the left foot off the floor
    events = (
        GaitEvent(EventKind.HEEL_STRIKE, R, 0.04, "kinematics"),
        GaitEvent(EventKind.HEEL_STRIKE, R, 0.05, "force_plate"),
        GaitEvent(EventKind.TOE_OFF, R, 0.06, "kinematics"),
        GaitEvent(EventKind.HEEL_STRIKE, L, 0.1, "kinematics"),
    )
    moved, moves = ik_touchdowns(FUNCTIONS, q, t, events)
    assert moves == {"right 0.040": pytest.approx(0.05, abs=1e-9)}
    assert moved[:2] == events[1:3]  # sorted by time
    assert moved[2] == GaitEvent(EventKind.HEEL_STRIKE, R, pytest.approx(0.09), "ik")
    assert moved[3] == events[3]
    with pytest.raises(InputError, match="heel strike timing"):
        ReconstructionSettings(heel_strike_timing="plates")


def test_options_from_the_command_line():
    """``--heel-contact`` and ``--heel-strike-timing`` reach the problem's settings; the
    defaults are the thesis's heel point and the detected events."""
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers())
    args = parser.parse_args(["reconstruct", "walk.c3d", "--out", "out"])
    problem = settings_from(args).problem
    assert (problem.heel_contact, problem.heel_strike_timing) == ("ankle", "events")
    args = parser.parse_args(
        ["reconstruct", "walk.c3d", "--out", "out", "--heel-contact", "fitted"]
        + ["--heel-strike-timing", "ik-contact"]
    )
    problem = settings_from(args).problem
    assert (problem.heel_contact, problem.heel_strike_timing) == ("fitted", "ik-contact")


def test_console_line_names_the_largest_motions():
    """The body carried 4 cm forward and 1.2 cm up over 0.4 s: the right heel, held over
    0-0.3 s, has moved 3 cm and 0.9 cm, the largest of the spans (the first on a tie)."""
    t = np.linspace(0.0, 0.4, 41)
    q = np.zeros((t.size, MODEL.nq))
    q[:, _pelvis("x")] = 0.04 * t / t[-1]
    q[:, _pelvis("z")] = 0.9 + 0.012 * t / t[-1]
    line = slip_line(contact_slip(FUNCTIONS, t, q, STAGES))
    assert "up to 3.0 cm horizontally (heel_right, 0.000-0.300 s)" in line
    assert "0.9 cm vertically (heel_right, 0.000-0.300 s)" in line
    assert slip_line([]) == "IK feet: no contact span in the stride"
