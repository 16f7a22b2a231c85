"""A foot whose forefoot comes down only after the other foot's toe off: the foot flat read
from the inverse kinematics, and the single support on the heel the stages then hold."""

from __future__ import annotations

import numpy as np
import pytest

from humoc.mocap import EventKind, GaitEvent, Side
from humoc.studies.gait_reconstruction import build_stages, contact_times
from humoc.studies.gait_reconstruction.events import MIN_PHASE_S
from humoc.studies.gait_reconstruction.stages import (
    SEQUENCES,
    StageSequence,
    double_supports,
    with_late_foot_flats,
)

R, L = Side.RIGHT, Side.LEFT
POINTS = [f"{p}_{s}" for s in (R, L) for p in ("heel", "hallux", "meta5")]

#: A stride from the left toe off (A = left), times [s].
EVENTS = {
    "toe_off_A": GaitEvent(EventKind.TOE_OFF, L, 0.00, "force_plate"),
    "heel_strike_A": GaitEvent(EventKind.HEEL_STRIKE, L, 0.40, "force_plate"),
    "toe_off_B": GaitEvent(EventKind.TOE_OFF, R, 0.50, "force_plate"),
    "heel_strike_B": GaitEvent(EventKind.HEEL_STRIKE, R, 0.90, "force_plate"),
    "toe_off_A_end": GaitEvent(EventKind.TOE_OFF, L, 1.00, "force_plate"),
}


class _Heights:
    """Stands in for ModelFunctions: the foot points' heights are the rows of ``q``."""

    def __init__(self):
        self.point_names = POINTS

    def point_index(self, name):
        return POINTS.index(name)

    @property
    def marker_positions(self):
        heights = self

        class _Map:
            def map(self, n):
                def evaluate(q_columns):  # (points, n): a frame a column
                    out = np.zeros((3, n, len(heights.point_names)))
                    out[2] = np.asarray(q_columns).T
                    return out.reshape(3, -1)

                return evaluate

        return _Map()


def _walk(left_forefoot_down_s: float, right_forefoot_up_until_s: float = -1.0):
    """Heights (points, frames) at 100 Hz over the stride: each heel on the floor through
    its stance, each forefoot on the floor from ``left_forefoot_down_s`` (left) or
    ``right_forefoot_up_until_s`` (right) until near its toe off, 5 cm up otherwise."""
    t = np.round(np.arange(-0.1, 1.3, 0.01), 3)
    z = np.full((len(POINTS), len(t)), 0.05)
    heel_r = (t <= 0.70) | (t >= 0.90)
    heel_l = (t <= -0.05) | ((t >= 0.40) & (t <= 0.75 + 0.3))
    fore_r = ((t > right_forefoot_up_until_s) & (t <= 0.49)) | (t >= 0.93)
    fore_l = (t <= -0.01) | ((t >= left_forefoot_down_s) & (t <= 0.99))
    for mask, name in (
        (heel_r, "heel_right"),
        (heel_l, "heel_left"),
        (fore_r, "hallux_right"),
        (fore_r, "meta5_right"),
        (fore_l, "hallux_left"),
        (fore_l, "meta5_left"),
    ):
        z[POINTS.index(name), mask] = 0.0
    return t, z


def test_foot_flat_in_double_support_keeps_the_sequence():
    t, z = _walk(left_forefoot_down_s=0.45)
    times = contact_times(_Heights(), z.T, t, EVENTS)
    assert times["foot_flat_A"] == pytest.approx(0.45)
    assert "foot_flat_B_start" not in times
    specs = SEQUENCES[StageSequence.HALLUX_PUSH_OFF]
    at = {k: e.time_s for k, e in EVENTS.items()} | times
    assert with_late_foot_flats(specs, at) == specs


def test_late_foot_flat_gives_a_single_support_on_the_heel():
    """The left forefoot comes down 60 ms after the right toe off: the left heel stage runs
    to the toe off, the left foot stands on its heel alone until its foot flat, and the
    flat-foot stance begins with the forefoot's impact; the stages still tile the stride."""
    t, z = _walk(left_forefoot_down_s=0.56)
    times = contact_times(_Heights(), z.T, t, EVENTS)
    assert times["foot_flat_A"] == pytest.approx(0.56)
    stages = build_stages(EVENTS, times, "hallux-push-off")
    names = [s.name for s in stages]
    assert names == [
        "B_flat",
        "B_forefoot",
        "B_forefoot_A_heel",
        "A_heel",
        "A_flat",
        "A_forefoot",
        "A_forefoot_B_heel",
        "A_hallux_B_flat",
    ]
    heel, alone, flat = stages[2:5]
    assert (heel.start_s, heel.end_s) == pytest.approx((0.40, 0.50))
    assert dict(alone.support) == {L: "heel", R: None} and not alone.spec.impact
    assert (alone.start_s, alone.end_s) == pytest.approx((0.50, 0.56))
    assert flat.spec.impact and flat.start_s == pytest.approx(0.56)
    for a, b in zip(stages, stages[1:], strict=False):
        assert a.end_s == pytest.approx(b.start_s)
    # the double support after the left heel strike is the heel stage alone
    first = double_supports(stages)[0]
    assert first.stages == (2,) and first.trailing is R and first.end_s == pytest.approx(0.50)


def test_just_late_foot_flat_is_a_minimal_heel_stance():
    """Down 10 ms after the toe off: a heel stance of MIN_PHASE_S (10 ms late), where the
    double support could end the foot flat 30 ms early at best."""
    t, z = _walk(left_forefoot_down_s=0.51)
    times = contact_times(_Heights(), z.T, t, EVENTS)
    assert times["foot_flat_A"] == pytest.approx(0.50 + MIN_PHASE_S)


def test_stance_foot_still_on_its_heel_at_the_stride_start():
    """The right forefoot is up until 0.05 s, after the stride's first toe off: the stride
    begins with the right foot on its heel and its foot flat is an impact."""
    t, z = _walk(left_forefoot_down_s=0.45, right_forefoot_up_until_s=0.05)
    times = contact_times(_Heights(), z.T, t, EVENTS)
    assert times["foot_flat_B_start"] == pytest.approx(0.06)
    stages = build_stages(EVENTS, times, "thesis")
    assert [s.name for s in stages[:2]] == ["B_heel", "B_flat"]
    assert dict(stages[0].support) == {R: "heel", L: None} and not stages[0].spec.impact
    assert stages[1].spec.impact and stages[1].start_s == pytest.approx(0.06)
    assert stages[0].start_s == pytest.approx(0.0) and len(stages) == 9


def test_late_foot_flat_after_the_stride_ends_its_last_heel_stage():
    """The right forefoot comes down after the stride's last toe off: the right heel stage
    runs to it and the stage from the right foot flat is dropped."""
    t, z = _walk(left_forefoot_down_s=0.45)
    for name in ("hallux_right", "meta5_right"):
        z[POINTS.index(name), t >= 0.93] = 0.05
        z[POINTS.index(name), t >= 1.05] = 0.0
    times = contact_times(_Heights(), z.T, t, EVENTS)
    assert times["foot_flat_B"] == pytest.approx(1.05)
    stages = build_stages(EVENTS, times, "hallux-push-off")
    assert stages[-1].name == "A_forefoot_B_heel"
    assert stages[-1].end_s == pytest.approx(1.00) and len(stages) == 7


def test_a_late_foot_flat_carries_into_the_next_stride():
    """Two strides: the first ends with the right foot on its heel (its forefoot down 50 ms
    after the first stride's last toe off); the second then begins on that heel, its foot
    flat at the same time, even where its own reading of the heights missed it."""
    from humoc.studies.gait_reconstruction.events import joined_contact_times

    second = {k: GaitEvent(e.kind, e.side, e.time_s + 1.0, e.source) for k, e in EVENTS.items()}
    first_times = {"heel_off_B": 0.38, "foot_flat_A": 0.45, "heel_off_A": 0.88, "foot_flat_B": 1.05}
    second_times = {
        "heel_off_B": 1.38,
        "foot_flat_A": 1.45,
        "heel_off_A": 1.88,
        "foot_flat_B": 1.93,
    }
    joined = joined_contact_times([EVENTS, second], [first_times, second_times])
    assert joined[0] == first_times
    assert joined[1]["foot_flat_B_start"] == pytest.approx(1.05)
    assert "foot_flat_B_start" not in second_times  # the inputs are not changed
    first, following = (
        build_stages(e, t, "hallux-push-off") for e, t in zip([EVENTS, second], joined, strict=True)
    )
    assert dict(first[-1].support) == {R: "heel", L: "forefoot"}
    assert dict(following[0].support) == {R: "heel", L: None}
    assert following[1].spec.impact and following[1].start_s == pytest.approx(1.05)
    # without a late foot flat nothing carries over
    on_time = dict(first_times, foot_flat_B=0.93)
    assert (
        "foot_flat_B_start"
        not in joined_contact_times([EVENTS, second], [on_time, second_times])[1]
    )


def test_heel_single_supports_are_listed():
    from humoc.studies.gait_reconstruction.stages import heel_single_supports

    t, z = _walk(left_forefoot_down_s=0.56, right_forefoot_up_until_s=0.05)
    stages = build_stages(EVENTS, contact_times(_Heights(), z.T, t, EVENTS), "hallux-push-off")
    found = heel_single_supports(stages)
    assert [side for side, _, _ in found] == [R, L]
    assert found[0][1:] == pytest.approx((0.0, 0.06))
    assert found[1][1:] == pytest.approx((0.50, 0.56))
    t, z = _walk(left_forefoot_down_s=0.45)
    assert (
        heel_single_supports(build_stages(EVENTS, contact_times(_Heights(), z.T, t, EVENTS))) == ()
    )


def test_a_carried_foot_flat_keeps_both_stages_positive():
    """The next stride's heel off 30 ms after its start leaves no room for a heel stage and a
    flat stage of MIN_PHASE_S each: the stride begins flat; with room, the carried foot flat
    is kept at least MIN_PHASE_S after the start and before the heel off."""
    from humoc.studies.gait_reconstruction.events import joined_contact_times

    second = {k: GaitEvent(e.kind, e.side, e.time_s + 1.0, e.source) for k, e in EVENTS.items()}
    first_times = {"heel_off_B": 0.38, "foot_flat_A": 0.45, "heel_off_A": 0.88, "foot_flat_B": 1.01}
    cramped = {"heel_off_B": 1.03, "foot_flat_A": 1.45, "heel_off_A": 1.88, "foot_flat_B": 1.93}
    joined = joined_contact_times([EVENTS, second], [first_times, cramped])
    assert "foot_flat_B_start" not in joined[1]
    roomy = dict(cramped, heel_off_B=1.30)
    carried = joined_contact_times([EVENTS, second], [first_times, roomy])[1]
    assert carried["foot_flat_B_start"] == pytest.approx(1.0 + MIN_PHASE_S)
    stages = build_stages(second, carried, "hallux-push-off")
    assert all(s.duration_s >= MIN_PHASE_S - 1e-12 for s in stages)
