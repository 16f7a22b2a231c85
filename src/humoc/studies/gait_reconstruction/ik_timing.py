"""Heel strikes timed by the inverse kinematics' feet: a kinematic heel strike moved to where
the IK foot touches the floor.

A heel strike detected from the markers (``source="kinematics"``) comes from a marker's
motion, not from the model's foot; where that foot is still centimetres above the floor at the
event (docs/reconstruction.md, "Why walks deviate from IK"), the heel stage begins with it held
on the floor where the IK has it in the air. With ``heel_strike_timing="ik-contact"`` such an
event is moved to the IK foot's touchdown, as heel off and foot flat are already read from
the IK's contact heights (:func:`contact_times`). Plate and file events are kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from enum import StrEnum

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.mocap import EventKind, GaitEvent
from humoc.studies.gait_reconstruction.events import CONTACT_HEIGHT_M

#: How far [s] from a kinematic heel strike its IK touchdown is looked for.
TOUCHDOWN_SEARCH_S = 0.15


class HeelStrikeTiming(StrEnum):
    """``ReconstructionSettings.heel_strike_timing``: ``"events"`` as given; ``"ik-contact"``
    kinematic heel strikes moved to the IK foot's touchdown (:func:`ik_touchdowns`)."""

    EVENTS = "events"
    IK_CONTACT = "ik-contact"


def ik_touchdowns(
    functions: ModelFunctions,
    q: np.ndarray,
    time_s: np.ndarray,
    events: Sequence[GaitEvent],
    points: Sequence[str] = ("heel", "hallux", "meta5"),
) -> tuple[tuple[GaitEvent, ...], dict[str, float]]:
    """``events`` with every kinematic heel strike moved to its foot's touchdown: the frame
    within ``TOUCHDOWN_SEARCH_S`` of it, nearest to it, where the lowest of the foot's
    ``points`` comes down to ``CONTACT_HEIGHT_M`` (above it the frame before); such an
    event gets ``source="ik"``. Where the window holds no touchdown the event is kept.

    Returns the events (sorted) and the moves [s] by ``"<side> <time>"`` of the moved events.
    """
    time_s = np.asarray(time_s, dtype=float)
    n = time_s.size
    positions = np.asarray(functions.marker_positions.map(n)(np.asarray(q).T)).reshape(3, n, -1)
    out, moves = [], {}
    for event in events:
        if event.kind is EventKind.HEEL_STRIKE and event.source == "kinematics":
            lowest = np.min(
                [positions[2, :, functions.point_index(f"{p}_{event.side}")] for p in points],
                axis=0,
            )
            down = lowest <= CONTACT_HEIGHT_M
            crossing = np.flatnonzero(down[1:] & ~down[:-1]) + 1
            near = crossing[np.abs(time_s[crossing] - event.time_s) <= TOUCHDOWN_SEARCH_S]
            if near.size:
                k = near[np.argmin(np.abs(time_s[near] - event.time_s))]
                moves[f"{event.side} {event.time_s:.3f}"] = float(time_s[k] - event.time_s)
                event = replace(event, time_s=float(time_s[k]), source="ik")
        out.append(event)
    return tuple(sorted(out, key=lambda e: e.time_s)), moves
