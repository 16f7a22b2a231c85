"""Gait events: heel strikes and toe offs from force plates or from marker kinematics.

* **Force plates.** A contact is a stretch where a plate's vertical force exceeds
  ``threshold_n`` (default :data:`DEFAULT_THRESHOLD_N` = 20 N, a common choice well above
  plate noise of a few newtons and below the ~100 N reached within ~10 ms of a heel strike)
  for at least 0.1 s; its first sample is a heel strike, its last a toe off, unless the
  contact touches the start or end of the recording (then that event was not observed). The
  contact belongs to the foot whose heel/toe midpoint lies nearest its mean centre of
  pressure (horizontal distance under 0.25 m and under 0.6 times the other foot's distance;
  a record's own ``foot``, as in OpenSim ``_r``/``_l`` columns, takes precedence); a contact
  no foot clearly owns (two feet on one plate) gives no events.
* **Kinematics** (Zeni, Richards and Higginson 2008, *Gait & Posture* 27:710-714). The heel
  and toe positions relative to the pelvis centre (mean of ASI, PSI, SACR markers), projected
  on the direction of the pelvis's horizontal velocity: a heel strike at each maximum of the
  heel's relative position, a toe off at each minimum of the toe's. Markers are gap-filled
  and low-passed at 6 Hz first; extrema closer than 0.3 s to another of the same kind, with
  a prominence under 0.05 m, next to a gap, or where the pelvis moves slower than 0.3 m/s
  are ignored, and a trial whose pelvis moves less than 0.5 m overall (static, sit-to-stand)
  has none.
* ``method="auto"``: plate events where a foot is on a plate, kinematic events for the rest
  (a kinematic event within 0.15 s of a plate event of the same kind and foot is replaced by
  it).

:func:`compare_with_file_events` reports each detected event's difference to the nearest
event of the same kind and foot stored in the file.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from enum import StrEnum

import numpy as np
from scipy.signal import find_peaks

from humoc.errors import InputError
from humoc.mocap.frames import MIN_PROGRESSION_M
from humoc.mocap.gaps import fill_gaps, low_pass
from humoc.mocap.marker_sets import PELVIS_MARKERS
from humoc.mocap.trial import EventKind, ForcePlateRecord, GaitEvent, Side, Trial
from humoc.options import choice

#: Vertical force [N] above which a foot is on a plate.
DEFAULT_THRESHOLD_N = 20.0
#: Shortest contact [s] that counts as a step.
MIN_CONTACT_S = 0.1
#: A kinematic event this close [s] to a plate event of the same kind and foot is replaced.
MERGE_WINDOW_S = 0.15
#: Pelvis horizontal speed [m/s] below which no kinematic event is sought (static trials,
#: sit-to-stand).
MIN_WALKING_SPEED_M_S = 0.3
_PREFIX = {Side.LEFT: "L", Side.RIGHT: "R"}


@dataclass(frozen=True)
class PlateContact:
    """One foot contact on one force record: ``[start_s, end_s]`` and the foot, if known."""

    plate: str
    start_s: float
    end_s: float
    foot: Side | None
    starts_in_recording: bool
    ends_in_recording: bool


@dataclass(frozen=True)
class EventComparison:
    """A detected event beside the nearest file event of the same kind and foot.

    ``difference_s`` = detected - file [s]; None (and ``file_time_s`` None) when the file has
    no event of that kind and foot near it.
    """

    detected: GaitEvent
    file_time_s: float | None
    difference_s: float | None


def _foot_midpoints(trial: Trial) -> dict[Side, np.ndarray]:
    markers = trial.markers
    feet = {}
    for side, prefix in _PREFIX.items():
        labels = [
            f"{prefix}{name}" for name in ("HEE", "TOE") if f"{prefix}{name}" in markers.labels
        ]
        if labels:
            block = markers.positions_m[:, [markers.index(label) for label in labels], :]
            count = np.isfinite(block).sum(axis=1)
            with np.errstate(all="ignore"):
                feet[side] = np.nansum(block, axis=1) / np.where(count > 0, count, np.nan)
    return feet


def plate_contacts(
    trial: Trial, threshold_n: float = DEFAULT_THRESHOLD_N
) -> tuple[PlateContact, ...]:
    """Every contact on every force record, with the foot it belongs to (module doc)."""
    feet = _foot_midpoints(trial)
    contacts = []
    for plate in trial.force_plates:
        loaded = plate.force_n[:, 2] > threshold_n
        padded = np.concatenate([[False], loaded, [False]])
        edges = np.flatnonzero(np.diff(padded.astype(int)))
        for start, stop in zip(edges[::2], edges[1::2], strict=True):
            times = plate.time_s[start:stop]
            if times[-1] - times[0] < MIN_CONTACT_S:
                continue
            foot = plate.foot if plate.foot is not None else _owner(plate, start, stop, trial, feet)
            contacts.append(
                PlateContact(
                    plate=plate.name,
                    start_s=float(times[0]),
                    end_s=float(times[-1]),
                    foot=foot,
                    starts_in_recording=start > 0,
                    ends_in_recording=stop < len(loaded),
                )
            )
    return tuple(sorted(contacts, key=lambda c: c.start_s))


def _owner(plate: ForcePlateRecord, start: int, stop: int, trial: Trial, feet) -> Side | None:
    """The foot nearest the centre of pressure (median over the contact's marker frames of
    the horizontal distance to each heel/toe midpoint); None when neither clearly is."""
    if len(feet) < 2:
        return None
    time = trial.markers.time_s
    window = (time >= plate.time_s[start]) & (time <= plate.time_s[stop - 1])
    if not window.any():
        return None
    centre = np.column_stack(
        [
            np.interp(
                time[window], plate.time_s[start:stop], plate.centre_of_pressure_m[start:stop, k]
            )
            for k in range(2)
        ]
    )
    distance = {}
    for side, midpoint in feet.items():
        gaps = np.linalg.norm(midpoint[window, :2] - centre, axis=1)
        distance[side] = np.nanmedian(gaps) if np.isfinite(gaps).any() else np.inf
    nearest = min(distance, key=distance.get)
    other = max(distance, key=distance.get)
    if distance[nearest] < 0.25 and distance[nearest] < 0.6 * distance[other]:
        return nearest
    return None


def force_plate_events(
    trial: Trial, threshold_n: float = DEFAULT_THRESHOLD_N
) -> tuple[GaitEvent, ...]:
    """Heel strikes and toe offs from the plates' contacts (module doc)."""
    events = []
    for contact in plate_contacts(trial, threshold_n):
        if contact.foot is None:
            continue
        if contact.starts_in_recording:
            events.append(
                GaitEvent(EventKind.HEEL_STRIKE, contact.foot, contact.start_s, "force_plate")
            )
        if contact.ends_in_recording:
            events.append(GaitEvent(EventKind.TOE_OFF, contact.foot, contact.end_s, "force_plate"))
    return tuple(sorted(events, key=lambda e: e.time_s))


def kinematic_events(trial: Trial, cutoff_hz: float = 6.0) -> tuple[GaitEvent, ...]:
    """Zeni et al. (2008) heel strikes and toe offs from heel, toe and pelvis markers."""
    markers = low_pass(fill_gaps(trial.markers, 0.2), cutoff_hz)
    pelvis_labels = [label for label in PELVIS_MARKERS if label in markers.labels]
    if not pelvis_labels:
        raise InputError(
            "markers",
            "no pelvis markers (LASI, RASI, LPSI, RPSI, SACR)",
            "rename the pelvis markers with a marker map",
            trial.source,
        )
    with warnings.catch_warnings():  # frames without any pelvis marker are NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        pelvis = np.nanmean(
            markers.positions_m[:, [markers.index(x) for x in pelvis_labels], :], axis=1
        )
    velocity = np.gradient(pelvis[:, :2], axis=0) * markers.rate_hz
    speed = np.linalg.norm(velocity, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        direction = velocity / speed
    walking = speed[:, 0] > MIN_WALKING_SPEED_M_S
    recorded = np.flatnonzero(np.isfinite(pelvis[:, 0]))
    if len(recorded) < 2 or np.linalg.norm(pelvis[recorded[-1], :2] - pelvis[recorded[0], :2]) < (
        MIN_PROGRESSION_M
    ):
        return ()  # not a walking trial
    time = markers.time_s
    separation = max(1, int(round(0.3 * markers.rate_hz)))
    events = []
    for side, prefix in _PREFIX.items():
        for name, kind, sign in (
            ("HEE", EventKind.HEEL_STRIKE, 1.0),
            ("TOE", EventKind.TOE_OFF, -1.0),
        ):
            label = f"{prefix}{name}"
            if label not in markers.labels:
                continue
            relative = np.sum((markers[label][:, :2] - pelvis[:, :2]) * direction, axis=1)
            signal = sign * relative
            valid = np.isfinite(signal)
            peaks, _ = find_peaks(
                np.where(valid, signal, -np.inf), distance=separation, prominence=0.05
            )
            for peak in peaks:
                inside = 0 < peak < len(signal) - 1
                if inside and valid[peak - 1] and valid[peak + 1] and walking[peak]:
                    events.append(GaitEvent(kind, side, _refine(time, signal, peak), "kinematics"))
    return tuple(sorted(events, key=lambda e: e.time_s))


def _refine(time: np.ndarray, signal: np.ndarray, peak: int) -> float:
    """Time of the extremum of the parabola through the peak sample and its neighbours."""
    before, at, after = signal[peak - 1 : peak + 2]
    curvature = before - 2 * at + after
    shift = 0.5 * (before - after) / curvature if curvature != 0 else 0.0
    step = time[1] - time[0]
    return float(time[peak] + np.clip(shift, -0.5, 0.5) * step)


class EventMethod(StrEnum):
    """Where :func:`detect_gait_events` takes the events from (module doc)."""

    AUTO = "auto"
    FORCE_PLATE = "force_plate"
    KINEMATICS = "kinematics"


def detect_gait_events(
    trial: Trial,
    method: EventMethod | str = EventMethod.AUTO,
    threshold_n: float = DEFAULT_THRESHOLD_N,
) -> tuple[GaitEvent, ...]:
    """Heel strikes and toe offs of a trial, sorted by time (module doc).

    Args:
        method: ``"force_plate"``, ``"kinematics"`` or ``"auto"`` (plates where a foot is on
            one, kinematics otherwise).
        threshold_n: vertical force [N] of a plate contact.
    """
    method = choice(EventMethod, method, "method")
    if method is EventMethod.FORCE_PLATE:
        return force_plate_events(trial, threshold_n)
    if method is EventMethod.KINEMATICS:
        return kinematic_events(trial)
    plate = list(force_plate_events(trial, threshold_n))
    merged = list(plate)
    for event in kinematic_events(trial):
        if not any(
            p.kind is event.kind
            and p.side is event.side
            and abs(p.time_s - event.time_s) < MERGE_WINDOW_S
            for p in plate
        ):
            merged.append(event)
    return tuple(sorted(merged, key=lambda e: e.time_s))


def compare_with_file_events(
    detected: tuple[GaitEvent, ...] | list[GaitEvent],
    file_events: tuple[GaitEvent, ...] | list[GaitEvent],
    max_difference_s: float = 0.2,
) -> tuple[EventComparison, ...]:
    """Each detected event with the nearest file event of the same kind and foot.

    A file event farther than ``max_difference_s`` (default 0.2 s, a fifth of a stride) does
    not count as the same event: the comparison then has no file time.
    """
    comparisons = []
    for event in detected:
        candidates = [
            f.time_s
            for f in file_events
            if f.kind is event.kind
            and f.side is event.side
            and abs(f.time_s - event.time_s) <= max_difference_s
        ]
        if not candidates:
            comparisons.append(EventComparison(event, None, None))
            continue
        nearest = min(candidates, key=lambda t: abs(t - event.time_s))
        comparisons.append(EventComparison(event, nearest, event.time_s - nearest))
    return tuple(comparisons)
