"""Foot contact from gait events and force plates: stance intervals, per-foot loads, CoP.

* Stance intervals of each foot come from its heel strikes and toe offs.
* Force plates are assigned to the foot whose heel-toe midpoint is nearest the plate's CoP
  while the plate is loaded; a foot's load is the sum of its plates.
* A foot's CoP is measured (eq. 4.2 on its plates) while one of its plates carries it; else it
  is estimated from markers as a point moving linearly from the heel to the toe marker over
  the stance (an approximation, reported as such).

Units SI; ground z = 0; arrays (n, 3) with xyz on the last axis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from humoc.mocap import EventKind, ForcePlateRecord, GaitEvent, Side
from humoc.stability.ground_points import centre_of_pressure, moment_about_origin

#: Vertical force [N] above which a plate or a foot counts as loaded.
LOAD_THRESHOLD_N = 20.0

SIDES = (Side.LEFT, Side.RIGHT)


def other(side: Side) -> Side:
    return Side.RIGHT if side is Side.LEFT else Side.LEFT


def events_of(events: Sequence[GaitEvent], kind: EventKind, side: Side | None = None):
    """Times [s] of the events of one kind (and side), sorted."""
    return sorted(e.time_s for e in events if e.kind is kind and (side is None or e.side is side))


def stance_intervals(
    events: Sequence[GaitEvent], side: Side, start_s: float, end_s: float
) -> list[tuple[float, float]]:
    """The stance intervals [heel strike, toe off] of one foot within [start_s, end_s].

    Before the foot's first event it is in stance if that event is a toe off; after its last
    event it is in stance if that is a heel strike.
    """
    own = sorted((e.time_s, e.kind) for e in events if e.side is side)
    intervals = []
    contact_start = start_s if own and own[0][1] is EventKind.TOE_OFF else None
    for time, kind in own:
        if kind is EventKind.HEEL_STRIKE:
            contact_start = time
        elif contact_start is not None:
            intervals.append((contact_start, time))
            contact_start = None
    if contact_start is not None:
        intervals.append((contact_start, end_s))
    return [(a, b) for a, b in intervals if b > start_s and a < end_s]


def in_stance(intervals, time_s) -> np.ndarray:
    """Boolean (n,): which times lie in one of the stance intervals."""
    t = np.asarray(time_s, dtype=float)
    inside = np.zeros(t.shape, dtype=bool)
    for a, b in intervals:
        inside |= (t >= a) & (t <= b)
    return inside


@dataclass(frozen=True)
class FootLoad:
    """The ground reaction on one foot from its force plates, on the kinematic time base.

    Attributes:
        force_n: (n, 3) [N]; zeros where no plate carries the foot.
        moment_nm: (n, 3) about the ground origin [N m].
        plates: names of the plates assigned to the foot.
    """

    force_n: np.ndarray
    moment_nm: np.ndarray
    plates: tuple[str, ...]

    @property
    def loaded(self) -> np.ndarray:
        return self.force_n[:, 2] > LOAD_THRESHOLD_N

    @property
    def centre_of_pressure_m(self) -> np.ndarray:
        """Eq. (4.2) on the foot's wrench; NaN where the foot is not loaded."""
        cop = centre_of_pressure(self.force_n, self.moment_nm)
        cop[~self.loaded] = np.nan
        return cop


def _resample(values, source_time, target_time) -> np.ndarray:
    values = np.nan_to_num(np.asarray(values, dtype=float))
    return np.stack(
        [np.interp(target_time, source_time, values[:, i], left=0, right=0) for i in range(3)],
        axis=1,
    )


def assign_plates(
    plates: Sequence[ForcePlateRecord], feet_m: Mapping[Side, np.ndarray], time_s
) -> dict[str, Side]:
    """Plate name -> the foot it carries (nearest heel-toe midpoint to the loaded plate's CoP).

    A record whose file names its foot (``ForcePlateRecord.foot``) keeps that foot.

    ``feet_m[side]`` is a (n, 3) point of each foot on the kinematic time base ``time_s`` (e.g.
    the heel-toe midpoint). Plates never loaded, or with no foot point, are left out.
    """
    assignment = {}
    for plate in plates:
        if plate.foot is not None:  # the file says which foot (OpenSim _r/_l columns)
            assignment[plate.name] = plate.foot
            continue
        loaded = plate.force_n[:, 2] > LOAD_THRESHOLD_N
        if not loaded.any():
            continue
        cop = plate.centre_of_pressure_m[loaded, :2]
        times = plate.time_s[loaded]
        distances = {}
        for side, point in feet_m.items():
            xy = np.stack([np.interp(times, time_s, point[:, i]) for i in range(2)], axis=1)
            d = np.linalg.norm(xy - cop, axis=1)
            if np.isfinite(d).any():
                distances[side] = np.nanmedian(d)
        if distances:
            assignment[plate.name] = min(distances, key=distances.get)
    return assignment


def foot_loads(
    plates: Sequence[ForcePlateRecord], assignment: Mapping[str, Side], time_s
) -> dict[Side, FootLoad]:
    """Per-foot wrench (sum of the foot's plates) resampled on ``time_s``."""
    t = np.asarray(time_s, dtype=float)
    loads = {}
    for side in SIDES:
        force = np.zeros((t.size, 3))
        moment = np.zeros((t.size, 3))
        names = []
        for plate in plates:
            if assignment.get(plate.name) is not side:
                continue
            names.append(plate.name)
            f = np.nan_to_num(plate.force_n)
            cop = np.nan_to_num(plate.centre_of_pressure_m)
            m = moment_about_origin(f, cop, np.nan_to_num(plate.free_moment_nm))
            force += _resample(f, plate.time_s, t)
            moment += _resample(m, plate.time_s, t)
        if names:
            loads[side] = FootLoad(force, moment, tuple(names))
    return loads


def estimated_centre_of_pressure(heel_m, toe_m, intervals, time_s) -> np.ndarray:
    """A foot's CoP from markers: linear from heel to toe over each stance, on the ground.

    ``s = (t - t_heel_strike) / (t_toe_off - t_heel_strike)``, ``r = heel + s (toe - heel)`` with
    the markers' ground projections; NaN outside stance. An approximation for feet that no
    force plate carries.
    """
    t = np.asarray(time_s, dtype=float)
    cop = np.full((t.size, 3), np.nan)
    for a, b in intervals:
        inside = (t >= a) & (t <= b)
        s = ((t[inside] - a) / (b - a))[:, None]
        cop[inside, :2] = heel_m[inside, :2] + s * (toe_m[inside, :2] - heel_m[inside, :2])
        cop[inside, 2] = 0.0
    return cop


def footprint(heel_m, toe_m, width_ratio: float = 0.38) -> np.ndarray:
    """A foot's outline on the ground from heel and toe marker positions, (4, 2) CCW [m].

    A rectangle along the heel-toe line, as wide as ``width_ratio`` times its length (the
    forefoot width ratio of :class:`humoc.model.BodyProportions`): an approximation.
    """
    heel = np.asarray(heel_m, dtype=float)[:2]
    toe = np.asarray(toe_m, dtype=float)[:2]
    axis = toe - heel
    length = np.linalg.norm(axis)
    if not np.isfinite(length) or length == 0:
        return np.full((4, 2), np.nan)
    lateral = np.array([-axis[1], axis[0]]) / length * 0.5 * width_ratio * length
    return np.array([heel - lateral, toe - lateral, toe + lateral, heel + lateral])
