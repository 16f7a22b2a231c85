"""The events that time a reconstructed stride: the stride's toe offs and heel strikes
(:func:`stride_events`), several strides in a row, the events a trial is reconstructed with,
and the heel off and foot flat read from the inverse kinematics (:func:`contact_times`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import EventKind, GaitEvent, Side, detect_gait_events
from humoc.mocap.events import MERGE_WINDOW_S

#: Height above the floor [m] within which a contact point counts as on the ground when heel
#: off and foot flat are read from the inverse kinematics.
CONTACT_HEIGHT_M = 0.01

#: The shortest phase [s]: a contact time stays this far inside its event interval.
MIN_PHASE_S = 0.02

#: How long [s] after the stride's last toe off the trailing foot's late foot flat is looked
#: for (:func:`contact_times`).
LATE_FOOT_FLAT_S = 0.3

#: How far [s] a solved phase switch may move from its event, by the event's source (force
#: plates, the file's own events, kinematic detection, the IK contact heights of heel off and
#: foot flat); the values are argued in docs/reconstruction.md ("Events").
EVENT_TOLERANCE_S = {"force_plate": 0.005, "file": 0.03, "kinematics": 0.05, "ik": 0.05}


def _other(side: Side) -> Side:
    return Side.LEFT if side is Side.RIGHT else Side.RIGHT


def _find(events, kind, side, after, before=math.inf):
    hits = [e for e in events if e.kind is kind and e.side is side and after < e.time_s < before]
    return min(hits, key=lambda e: e.time_s) if hits else None


def stride_events(
    events: Sequence[GaitEvent], start_s: float | None = None, source: str = ""
) -> dict[str, GaitEvent]:
    """The five events of a stride from a toe off of foot A to A's next toe off (§1.2).

    Returns ``toe_off_A``, ``heel_strike_A``, ``toe_off_B``, ``heel_strike_B``,
    ``toe_off_A_end`` and, where recorded, ``heel_strike_B_before`` (B's heel strike that
    began its stance). With ``start_s`` the stride whose first toe off is nearest that time is
    taken; otherwise the complete stride with the most force-plate events among these six
    (the earliest on a tie).

    Raises:
        InputError: no complete stride (a missing event, or events out of order).
    """
    ordered = sorted(events, key=lambda e: e.time_s)
    toe_offs = [e for e in ordered if e.kind is EventKind.TOE_OFF]
    if not toe_offs:
        raise InputError(
            "events", "no toe off in the trial", "give a trial with a whole stride", source
        )
    candidates, problems = [], []
    for first in toe_offs:
        a, b = first.side, _other(first.side)
        hs_a = _find(ordered, EventKind.HEEL_STRIKE, a, first.time_s)
        to_b = _find(ordered, EventKind.TOE_OFF, b, first.time_s)
        hs_b = _find(ordered, EventKind.HEEL_STRIKE, b, first.time_s)
        end = _find(ordered, EventKind.TOE_OFF, a, first.time_s)
        chain = [first, hs_a, to_b, hs_b, end]
        if any(e is None for e in chain):
            problems.append(f"{a} toe off at {first.time_s:.3f} s: no complete stride after it")
            continue
        times = [e.time_s for e in chain]
        if not all(x < y for x, y in zip(times, times[1:], strict=False)):
            problems.append(
                f"{a} toe off at {first.time_s:.3f} s: events out of order "
                "(need toe off A < heel strike A < toe off B < heel strike B < toe off A)"
            )
            continue
        names = ("toe_off_A", "heel_strike_A", "toe_off_B", "heel_strike_B", "toe_off_A_end")
        found = dict(zip(names, chain, strict=True))
        before = [
            e
            for e in ordered
            if e.kind is EventKind.HEEL_STRIKE and e.side is b and e.time_s < first.time_s
        ]
        if before:
            found["heel_strike_B_before"] = before[-1]
        candidates.append(found)
    if not candidates:
        raise InputError(
            "events",
            "no complete stride from a toe off to the same foot's next toe off: "
            + "; ".join(problems[:3]),
            "check the trial's events (heel strikes and toe offs of both feet, in order)",
            source,
        )
    if start_s is not None:
        return min(candidates, key=lambda c: abs(c["toe_off_A"].time_s - start_s))

    def plate_count(c):  # the stance-bounding events of both feet, the one before included
        return sum(e.source == "force_plate" for e in c.values())

    best = max(plate_count(c) for c in candidates)
    return next(c for c in candidates if plate_count(c) == best)


def consecutive_strides(
    events: Sequence[GaitEvent], count: int = 1, start_s: float | None = None, source: str = ""
) -> list[dict[str, GaitEvent]]:
    """``count`` consecutive strides (:func:`stride_events`), the first as ``stride_events``
    picks it, each next one starting at the previous one's last toe off.

    Raises:
        InputError: ``count`` < 1, or the trial has fewer complete strides from the first.
    """
    if count < 1:
        raise InputError("strides", f"must be at least 1, got {count}", "ask for 1 or more", source)
    strides = [stride_events(events, start_s, source)]
    while len(strides) < count:
        end = strides[-1]["toe_off_A_end"]
        following = stride_events(events, end.time_s, source)
        if abs(following["toe_off_A"].time_s - end.time_s) > 1e-9:
            raise InputError(
                "strides",
                f"the trial has only {len(strides)} complete stride(s) from "
                f"{strides[0]['toe_off_A'].time_s:.3f} s, {count} asked for",
                "ask for fewer strides",
                source,
            )
        strides.append(following)
    return strides


def reconstruction_events(trial) -> tuple[GaitEvent, ...]:
    """The events a reconstruction is timed by: :func:`humoc.mocap.detect_gait_events`
    (plates first, kinematics elsewhere), with every kinematic event replaced by the trial's
    own event of the same kind and foot within ``MERGE_WINDOW_S``, where the file has one.

    The file's events are the laboratory's (set on the plates or by its own detection); how
    they compare with the plates and the kinematic events: docs/reconstruction.md.
    """
    detected = list(detect_gait_events(trial))
    recorded = [e for e in trial.events if e.kind in (EventKind.HEEL_STRIKE, EventKind.TOE_OFF)]
    out = []
    for event in detected:
        if event.source == "kinematics":
            near = [
                f
                for f in recorded
                if f.kind is event.kind
                and f.side is event.side
                and abs(f.time_s - event.time_s) < MERGE_WINDOW_S
            ]
            if near:
                event = min(near, key=lambda f: abs(f.time_s - event.time_s))
        out.append(event)
    return tuple(sorted(out, key=lambda e: e.time_s))


def contact_times(
    functions: ModelFunctions, q, time_s, events: dict[str, GaitEvent]
) -> dict[str, float]:
    """Heel off of each stance foot and foot flat after each heel strike, from the contact
    point heights of the inverse kinematics (``CONTACT_HEIGHT_M``); fallbacks at 60 % and
    30 % of the event interval where the heights never say.

    A foot flat stays inside the double support after its heel strike, unless the IK's
    forefoot comes down only after the other foot's toe off: then it is that later time (at
    least ``MIN_PHASE_S`` after the toe off, which is nearer the IK's than the double
    support's last admissible time), and :func:`~.stages.build_stages` puts a single support
    on the heel between the toe off and the foot flat. Where stance foot B's forefoot is still
    off the floor at the stride's first toe off, ``foot_flat_B_start`` is the time it comes
    down (before B's heel off)."""
    a = events["toe_off_A"].side
    b = _other(a)
    n = len(time_s)
    positions = np.asarray(functions.marker_positions.map(n)(q.T)).reshape(3, n, -1)

    def z(point):
        return positions[2, :, functions.point_index(point)]

    def forefoot(side):
        return np.maximum(z(f"hallux_{side}"), z(f"meta5_{side}"))

    def heel_off(side, start, end):
        heel = z(f"heel_{side}")
        down = np.flatnonzero((time_s > start) & (time_s < end) & (heel <= CONTACT_HEIGHT_M))
        t = time_s[down[-1]] if down.size else start + 0.6 * (end - start)
        return float(np.clip(t, start + MIN_PHASE_S, end - MIN_PHASE_S))

    def first_down(side, start, end):
        down = np.flatnonzero(
            (time_s > start) & (time_s < end) & (forefoot(side) <= CONTACT_HEIGHT_M)
        )
        return float(time_s[down[0]]) if down.size else None

    def foot_flat(side, start, toe_off, until):
        t = first_down(side, start, until - MIN_PHASE_S)
        if t is not None and t > toe_off:  # a single support on the heel, MIN_PHASE_S at least
            return max(t, toe_off + MIN_PHASE_S)
        t = start + 0.3 * (toe_off - start) if t is None else t
        return float(np.clip(t, start + MIN_PHASE_S, toe_off - MIN_PHASE_S))

    e = {k: v.time_s for k, v in events.items()}
    out = {"heel_off_B": heel_off(b, e["toe_off_A"], e["heel_strike_A"])}
    start = e["toe_off_A"]
    if forefoot(b)[min(np.searchsorted(time_s, start), n - 1)] > CONTACT_HEIGHT_M:
        landed = first_down(b, start, out["heel_off_B"] - MIN_PHASE_S)
        if landed is not None:
            out["foot_flat_B_start"] = max(landed, start + MIN_PHASE_S)
    heel_off_a = heel_off(a, e["toe_off_B"], e["heel_strike_B"])
    out["foot_flat_A"] = foot_flat(a, e["heel_strike_A"], e["toe_off_B"], heel_off_a)
    out["heel_off_A"] = heel_off_a
    # B's heel off after the stride is not read: its foot flat is looked for up to
    # LATE_FOOT_FLAT_S after the stride's last toe off
    late_end = e["toe_off_A_end"] + LATE_FOOT_FLAT_S + MIN_PHASE_S
    out["foot_flat_B"] = foot_flat(b, e["heel_strike_B"], e["toe_off_A_end"], late_end)
    return out


def joined_contact_times(
    stride_event_sets: Sequence[dict[str, GaitEvent]], stride_contact_times: Sequence[dict]
) -> list[dict[str, float]]:
    """The contact times of consecutive strides made to agree where they meet: a stride whose
    trailing foot lands flat only after its last toe off (a late ``foot_flat_B``) hands that
    foot flat to the next stride as its ``foot_flat_B_start``, so that the next stride begins
    with the foot on its heel, as the one before ended it (both of its stages at least
    ``MIN_PHASE_S`` long; where the next stride's heel off leaves no room for that, it begins
    flat, as before)."""
    out = [dict(times) for times in stride_contact_times]
    for index in range(1, len(out)):
        before, end = out[index - 1], stride_event_sets[index - 1]["toe_off_A_end"].time_s
        latest = out[index]["heel_off_B"] - MIN_PHASE_S  # B's flat stance keeps MIN_PHASE_S
        if before["foot_flat_B"] > end and latest >= end + MIN_PHASE_S:
            landed = max(before["foot_flat_B"], end + MIN_PHASE_S)
            out[index]["foot_flat_B_start"] = min(landed, latest)
    return out


def flat_foot_windows(events: dict[str, GaitEvent]) -> dict[Side, tuple[float, float]]:
    """10-35 % of each foot's stance: A's from its heel strike to its toe off ending the
    stride, B's from the heel strike before the stride (if recorded; else the first quarter
    of its stance in the stride)."""
    a = events["toe_off_A"].side
    b = _other(a)
    hs_a, end = events["heel_strike_A"].time_s, events["toe_off_A_end"].time_s
    windows = {a: (hs_a + 0.10 * (end - hs_a), hs_a + 0.35 * (end - hs_a))}
    to_b = events["toe_off_B"].time_s
    if "heel_strike_B_before" in events:
        hs_b = events["heel_strike_B_before"].time_s
        windows[b] = (hs_b + 0.10 * (to_b - hs_b), hs_b + 0.35 * (to_b - hs_b))
    else:
        start = events["toe_off_A"].time_s
        windows[b] = (start, start + 0.25 * (to_b - start))
    return windows


def forefoot_windows(
    stride_event_sets: Sequence[dict[str, GaitEvent]], stride_contact_times: Sequence[dict]
) -> dict[Side, list[tuple[float, float]]]:
    """Each foot's intervals from heel off to toe off within the strides (the contact times
    of :func:`contact_times`)."""
    out: dict[Side, list[tuple[float, float]]] = {Side.RIGHT: [], Side.LEFT: []}
    for events, times in zip(stride_event_sets, stride_contact_times, strict=True):
        a = events["toe_off_A"].side
        out[_other(a)].append((times["heel_off_B"], events["toe_off_B"].time_s))
        out[a].append((times["heel_off_A"], events["toe_off_A_end"].time_s))
    return out
