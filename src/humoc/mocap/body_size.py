"""Body mass from the force plates, body height from a static trial's markers, and the check
that a walking trial is one.

**Mass from the plates** (:func:`mass_from_plates`; g = ``STANDARD_GRAVITY_M_S2``):

* *Quiet standing*: the longest stretch of at least :data:`QUIET_WINDOW_S` in which the summed
  vertical plate force varies by less than :data:`QUIET_VARIATION` (coefficient of variation)
  and exceeds 200 N: m = mean(F_z) / g, spread = std(F_z) / g.
* Otherwise the *stride impulse* of a walk (:func:`mass_from_stride_impulse`): over one stride
  of steady walking the vertical momentum returns to its value, so the vertical impulse of
  the ground on both feet is m g T (T the stride time). One whole stance of each foot, each a
  clean strike on its plate (heel strike to toe off inside the recording, the foot's heel and
  toe markers within the margin of the plate's corners, the other foot not on that plate:
  :mod:`humoc.mocap.plate_geometry`), together carry that impulse, so
  m = (J_left + J_right) / (g T) for each pair of such stances of opposite feet that are two
  steps of one stride (the second begins :data:`STEP_FRACTION` of a stride after the first)
  while the pelvis moves at :data:`MIN_WALKING_SPEED_M_S` or more. T is the mean of the
  strides (heel strike to heel strike and toe off to toe off of the same foot, both events
  from the plates or both from the kinematics) that begin or end at those stances' events,
  after dropping those more than :data:`STRIDE_TOLERANCE` from their median (spurious
  kinematic events); m is the mean over pairs, the spread the standard deviation of m over
  every pair and stride taken. Stances that are not clean are named, with the reason, in
  ``BodySizeEstimate.details``.
* Otherwise *plate-supported frames* of a walk: the frames in which every foot is either in
  swing or on a force plate (stance from the gait events of :func:`detect_gait_events`, on a
  plate from :func:`plate_contacts`). There the plates measure the whole support, so
  F_z = m (g + a_z) with a_z the vertical acceleration of the pelvis markers' mean (low-passed
  at 6 Hz; the pelvis stands for the centre of mass): m is the least-squares fit
  sum F_z (g + a_z) / sum (g + a_z)^2, the spread the standard deviation of the per-frame
  values F_z / (g + a_z). A spread over :data:`MAX_SUPPORTED_SPREAD` of the mass gives no
  mass (the pelvis does not stand for the centre of mass there).

**Height from a static trial** (:func:`height_from_markers`): the median height above the
floor (z = 0) of the head markers / 0.96, else C7 / 0.87, else the ASIS / 0.58 (ratios of the
recordings with a stored height; about 2 % for the head and C7, 5 % for the ASIS). Without a
static trial, the frames of the walk where the pelvis is highest (mid-stance, within 1 cm)
stand in for it (``"walk markers"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from humoc.errors import InputError
from humoc.mocap.events import (
    DEFAULT_THRESHOLD_N,
    MERGE_WINDOW_S,
    detect_gait_events,
    force_plate_events,
    kinematic_events,
    plate_contacts,
)
from humoc.mocap.gaps import fill_gaps, low_pass
from humoc.mocap.plate_geometry import StrikeCheck, check_strike
from humoc.mocap.plates import resample_force_plate
from humoc.mocap.trial import EventKind, GaitEvent, Side, Trial
from humoc.model import STANDARD_GRAVITY_M_S2

QUIET_WINDOW_S = 0.5
QUIET_VARIATION = 0.02
#: Fewer plate-supported frames than this give no mass.
MIN_SUPPORTED_FRAMES = 10
#: Plate-supported frames whose per-frame masses scatter by more than this fraction of the
#: mass give none (the pelvis is then no stand-in for the centre of mass; docs/mocap.md).
MAX_SUPPORTED_SPREAD = 0.3
#: A walking trial's pelvis must travel at least this far [m] (half a stride).
MIN_WALK_DISTANCE_M = 0.5
#: Strides farther than this fraction from the median of those found are dropped.
STRIDE_TOLERANCE = 0.2
#: A stance longer than this fraction of the stride is no single foot's (two feet in turn).
MAX_STANCE_FRACTION = 0.8
#: Two stances of a pair must begin this far apart, as fractions of the stride (one step).
STEP_FRACTION = (0.25, 0.75)
#: The pelvis must move at least this fast [m/s] (median over the pair) for the stride impulse.
MIN_WALKING_SPEED_M_S = 0.3
#: Events closer than this [s] to a stance's own are not the next stride's.
_MIN_STRIDE_S = 0.25
#: The impulse is integrated this far [s] beyond a contact's threshold crossings.
_IMPULSE_PAD_S = 0.02
_PREFIX = {Side.LEFT: "L", Side.RIGHT: "R"}
_PELVIS = ("LASI", "RASI", "LPSI", "RPSI", "SACR")
_HEIGHT_RATIOS = ((("LFHD", "RFHD", "LBHD", "RBHD"), 0.96, "head"), (("C7",), 0.87, "C7"))
_ASIS_RATIO = 0.58
#: A given or stored mass more than this far [%] from what the plates weigh (and more than
#: twice the plates' spread) is reported (:meth:`BodySize.mass_note`).
MASS_CHECK_PERCENT = 3.0


@dataclass(frozen=True)
class BodySizeEstimate:
    """A body mass [kg] or height [m] found in the data, how, and its spread."""

    value: float
    spread: float
    source: str  # "force plates" or "static markers"
    method: str
    frames: int
    details: tuple[str, ...] = ()

    def describe(self, unit: str) -> str:
        return (
            f"{self.value:.4g} {unit} from the {self.source} ({self.method}, {self.frames} "
            f"frames, spread {self.spread:.2g} {unit})"
        )

    def to_dict(self) -> dict:
        return {
            "value": self.value,
            "spread": self.spread,
            "source": self.source,
            "method": self.method,
            "frames": self.frames,
            "details": list(self.details),
        }


def _plate_force(trial: Trial) -> np.ndarray | None:
    """Summed vertical plate force at the marker frames (NaN where a plate has no sample)."""
    if not trial.force_plates or trial.markers.n_frames < 2:
        return None
    time = trial.markers.time_s
    total = np.zeros(len(time))
    for plate in trial.force_plates:
        total += resample_force_plate(plate, time).force_n[:, 2]
    return total


def _quiet(total: np.ndarray, rate_hz: float) -> np.ndarray | None:
    window = max(int(round(QUIET_WINDOW_S * rate_hz)), 3)
    best = None
    start = 0
    n = len(total)
    while start + window <= n:
        stop = start + window
        block = total[start:stop]
        if (
            np.isfinite(block).all()
            and block.mean() > 200
            and block.std() < QUIET_VARIATION * block.mean()
        ):
            while stop < n and np.isfinite(total[stop]):
                grown = total[start : stop + 1]
                if grown.std() >= QUIET_VARIATION * grown.mean():
                    break
                stop += 1
            if best is None or stop - start > best[1] - best[0]:
                best = (start, stop)
            start = stop
        else:
            start += max(window // 4, 1)
    return None if best is None else np.arange(*best)


def _pelvis_acceleration(trial: Trial) -> np.ndarray | None:
    present = [label for label in _PELVIS if label in trial.markers.labels]
    if not present:
        return None
    markers = low_pass(fill_gaps(trial.markers), 6.0)
    z = np.nanmean(markers.positions_m[:, [markers.index(p) for p in present], 2], axis=1)
    dt = 1.0 / markers.rate_hz
    return np.gradient(np.gradient(z, dt), dt)


def _pelvis_speed(trial: Trial) -> np.ndarray | None:
    """Horizontal speed [m/s] of the pelvis markers' mean at the marker frames."""
    present = [label for label in _PELVIS if label in trial.markers.labels]
    if not present or trial.markers.n_frames < 3:
        return None
    markers = low_pass(fill_gaps(trial.markers), 6.0)
    columns = [markers.index(p) for p in present]
    centre = _mean_xy(markers.positions_m[:, columns, :2])
    return np.linalg.norm(np.gradient(centre, 1.0 / markers.rate_hz, axis=0), axis=1)


def _mean_xy(values: np.ndarray) -> np.ndarray:
    """Mean over axis 1 of (n, m, 2) finite values (NaN where none), without warnings."""
    count = np.isfinite(values).all(axis=2).sum(axis=1)[:, None]
    total = np.nansum(values, axis=1)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _supported(trial: Trial) -> np.ndarray:
    """Frames in which each foot is in swing or on a plate (module doc)."""
    time = trial.markers.time_s
    events = detect_gait_events(trial)
    on_plate = {side: np.zeros(len(time), bool) for side in Side}
    for contact in plate_contacts(trial):
        if contact.foot is not None:
            on_plate[contact.foot] |= (time >= contact.start_s) & (time <= contact.end_s)
    covered = np.ones(len(time), bool)
    for side in Side:
        own = sorted((e.time_s, e.kind) for e in events if e.side == side)
        known = np.zeros(len(time), bool)
        swing = np.zeros(len(time), bool)
        for (t0, kind), (t1, _) in zip(own[:-1], own[1:], strict=True):
            inside = (time >= t0) & (time < t1)
            known |= inside
            if kind is EventKind.TOE_OFF:
                swing |= inside
        covered &= known & (swing | on_plate[side])
    return covered


@dataclass(frozen=True)
class PlateStance:
    """One foot's whole stance on one plate (heel strike to toe off inside the recording).

    ``impulse_ns`` is the vertical impulse [N s] of the plate over the contact; ``check`` the
    clean-strike check (:func:`humoc.mocap.plate_geometry.check_strike`) of the foot's heel
    and toe markers; ``reason`` why the stance does not count for the stride impulse, else
    None.
    """

    plate: str
    foot: Side
    start_s: float
    end_s: float
    impulse_ns: float
    check: StrikeCheck
    reason: str | None


def _stance_mask(events: Sequence[GaitEvent], side: Side, time: np.ndarray) -> np.ndarray:
    """Frames in which one foot is in stance by its events (before its first event: stance if
    that is a toe off; after its last: stance if that is a heel strike)."""
    own = sorted((e.time_s, e.kind) for e in events if e.side is side)
    mask = np.zeros(len(time), bool)
    if not own:
        return mask
    start = -np.inf if own[0][1] is EventKind.TOE_OFF else None
    for t, kind in own:
        if kind is EventKind.HEEL_STRIKE:
            start = t if start is None else start
        elif start is not None:
            mask |= (time >= start) & (time <= t)
            start = None
    if start is not None:
        mask |= time >= start
    return mask


def _foot_points(trial: Trial, side: Side, frames: np.ndarray) -> dict[str, np.ndarray]:
    markers = trial.markers
    labels = [f"{_PREFIX[side]}{name}" for name in ("HEE", "TOE")]
    return {label: markers[label][frames] for label in labels if label in markers.labels}


def plate_stances(trial: Trial, events: Sequence[GaitEvent]) -> list[PlateStance]:
    """Every foot contact on a plate that is a whole stance, with its impulse and its
    clean-strike check (margin
    :data:`humoc.mocap.plate_geometry.CLEAN_STRIKE_MARGIN_M`); sorted by time."""
    plates = {plate.name: plate for plate in trial.force_plates}
    time = trial.markers.time_s
    stance = {side: _stance_mask(events, side, time) for side in Side}
    stances = []
    for contact in plate_contacts(trial):
        if contact.foot is None or not (contact.starts_in_recording and contact.ends_in_recording):
            continue
        plate = plates[contact.plate]
        window = (plate.time_s >= contact.start_s - _IMPULSE_PAD_S) & (
            plate.time_s <= contact.end_s + _IMPULSE_PAD_S
        )
        step = float(np.median(np.diff(plate.time_s)))
        impulse = float(np.sum(np.clip(np.nan_to_num(plate.force_n[window, 2]), 0, None)) * step)
        frames = np.flatnonzero((time >= contact.start_s) & (time <= contact.end_s))
        other = Side.RIGHT if contact.foot is Side.LEFT else Side.LEFT
        unloaded = [
            (p.corners_m, np.interp(time[frames], p.time_s, p.force_n[:, 2]) < DEFAULT_THRESHOLD_N)
            for p in trial.force_plates
            if p.name != plate.name
        ]
        check = check_strike(
            plate.corners_m,
            _foot_points(trial, contact.foot, frames),
            _foot_points(trial, other, frames),
            stance[other][frames],
            plate.name,
            unloaded_plates=unloaded,
        )
        stances.append(
            PlateStance(
                contact.plate,
                contact.foot,
                contact.start_s,
                contact.end_s,
                impulse,
                check,
                check.reason,
            )
        )
    return stances


def _strides(sources: Sequence[Sequence[GaitEvent]], stance: PlateStance) -> list[float]:
    """The strides of the stance's foot that begin or end at its heel strike or toe off, each
    between two events of one source (plates or kinematics: their timings differ by a
    source-specific bias that cancels within one source only)."""
    strides = []
    for kind, at in ((EventKind.HEEL_STRIKE, stance.start_s), (EventKind.TOE_OFF, stance.end_s)):
        for events in sources:
            times = sorted(e.time_s for e in events if e.side is stance.foot and e.kind is kind)
            near = [t for t in times if abs(t - at) < MERGE_WINDOW_S]
            if not near:
                continue
            anchor = min(near, key=lambda t: abs(t - at))
            before = [t for t in times if t < anchor - _MIN_STRIDE_S]
            after = [t for t in times if t > anchor + _MIN_STRIDE_S]
            if before:
                strides.append(anchor - before[-1])
            if after:
                strides.append(after[0] - anchor)
    return strides


def _event_sources(trial: Trial) -> tuple[tuple[GaitEvent, ...], ...]:
    try:
        kinematic = kinematic_events(trial)
    except InputError:  # no pelvis markers: the plates' events only
        kinematic = ()
    return force_plate_events(trial), kinematic


def mass_from_stride_impulse(
    trial: Trial, events: Sequence[GaitEvent] | None = None
) -> BodySizeEstimate | None:
    """Body mass from the vertical impulse of one whole, clean stance of each foot over the
    stride time (module doc), or None when the plates hold no such pair of stances.

    ``events`` default to :func:`detect_gait_events` of the trial."""
    return _stride_impulse(trial, events)[0]


def _stride_impulse(
    trial: Trial, events: Sequence[GaitEvent] | None = None
) -> tuple[BodySizeEstimate | None, tuple[str, ...]]:
    """The stride-impulse estimate, and the stances it looked at (with why each was not
    used) also when it gives none."""
    if not trial.force_plates:
        return None, ()
    events = detect_gait_events(trial) if events is None else tuple(events)
    stances = plate_stances(trial, events)
    sources = _event_sources(trial)
    strides = [s for stance in stances for s in _strides(sources, stance)]
    if not strides:
        return None, ()
    typical = float(np.median(strides))
    kept = [s for s in strides if abs(s - typical) <= STRIDE_TOLERANCE * typical]
    details = []
    usable = []
    for stance in stances:
        reason = stance.reason
        if reason is None and stance.end_s - stance.start_s > MAX_STANCE_FRACTION * typical:
            reason = (
                f"{stance.end_s - stance.start_s:.2f} s of contact, over "
                f"{MAX_STANCE_FRACTION:.0%} of the {typical:.2f} s stride (two feet in turn)"
            )
        label = f"{stance.foot} foot on {stance.plate} {stance.start_s:.3f}-{stance.end_s:.3f} s"
        if reason is None:
            usable.append(stance)
            details.append(f"{label}: {stance.impulse_ns:.1f} N s")
        else:
            details.append(f"{label}: not used, {reason}")
    values, pairs = [], []
    speed = _pelvis_speed(trial)
    for first, second in zip(usable[:-1], usable[1:], strict=True):
        step = second.start_s - first.start_s
        if first.foot is second.foot or not (
            STEP_FRACTION[0] * typical <= step <= STEP_FRACTION[1] * typical
        ):
            continue  # not two steps of one stride
        span = (trial.markers.time_s >= first.start_s) & (trial.markers.time_s <= second.end_s)
        moving = np.array([]) if speed is None else speed[span][np.isfinite(speed[span])]
        if not moving.size or np.median(moving) <= MIN_WALKING_SPEED_M_S:
            continue  # not walking (standing up, turning on the spot)
        own = [
            s
            for s in _strides(sources, first) + _strides(sources, second)
            if abs(s - typical) <= STRIDE_TOLERANCE * typical
        ]
        if not own:
            continue
        impulse = first.impulse_ns + second.impulse_ns
        pairs.append(impulse / (STANDARD_GRAVITY_M_S2 * float(np.mean(own))))
        values += [impulse / (STANDARD_GRAVITY_M_S2 * s) for s in own]
    if not pairs:
        details.append("no two clean stances of opposite feet a step apart while walking")
        return None, tuple(details)
    frames = int(
        sum(
            np.sum((trial.markers.time_s >= s.start_s) & (trial.markers.time_s <= s.end_s))
            for s in usable
        )
    )
    details.append(
        f"stride {np.mean(kept):.3f} s (mean of {len(kept)} of {len(strides)} strides within "
        f"{STRIDE_TOLERANCE:.0%} of their median); {len(pairs)} pair(s) of stances"
    )
    estimate = BodySizeEstimate(
        float(np.mean(pairs)),
        float(np.std(values)),
        "force plates",
        f"stride impulse, {len(pairs)} pair{'s' if len(pairs) > 1 else ''} of clean plate stances",
        frames,
        tuple(details),
    )
    return estimate, estimate.details


def mass_from_plates(trial: Trial) -> BodySizeEstimate | None:
    """The body mass the plates weigh (module doc): quiet standing, else the stride impulse,
    else the plate-supported frames; None when they cannot tell."""
    total = _plate_force(trial)
    if total is None:
        return None
    frames = _quiet(total, trial.markers.rate_hz)
    if frames is not None:
        values = total[frames] / STANDARD_GRAVITY_M_S2
        return BodySizeEstimate(
            float(values.mean()), float(values.std()), "force plates", "quiet standing", len(frames)
        )
    stride, looked_at = _stride_impulse(trial)
    if stride is not None:
        return stride
    supported = mass_from_supported_frames(trial)
    if supported is not None and looked_at:
        supported = replace(supported, details=("stride impulse: " + "; ".join(looked_at),))
    return supported


def mass_from_supported_frames(trial: Trial) -> BodySizeEstimate | None:
    """Body mass from the walk's plate-supported frames, F_z = m (g + a_z) (module doc), or
    None with fewer than :data:`MIN_SUPPORTED_FRAMES` of them, or when the per-frame values
    scatter by more than :data:`MAX_SUPPORTED_SPREAD` of the mass (the pelvis then does not
    stand for the centre of mass: a sit-to-stand, not a walk)."""
    total = _plate_force(trial)
    acceleration = _pelvis_acceleration(trial)
    if total is None or acceleration is None:
        return None
    use = _supported(trial) & np.isfinite(total) & np.isfinite(acceleration) & (total > 50.0)
    if use.sum() < MIN_SUPPORTED_FRAMES:
        return None
    load = STANDARD_GRAVITY_M_S2 + acceleration[use]
    mass = float(np.sum(total[use] * load) / np.sum(load * load))
    per_frame = total[use] / load
    if np.std(per_frame) > MAX_SUPPORTED_SPREAD * mass:
        return None
    return BodySizeEstimate(
        mass,
        float(np.std(per_frame)),
        "force plates",
        "plate-supported frames of the walk",
        int(use.sum()),
    )


def _mean_z(values: np.ndarray) -> np.ndarray:
    """Mean over axis 1 of the finite values (NaN where none), without warnings."""
    count = np.isfinite(values).sum(axis=1)
    total = np.nansum(values, axis=1)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _standing(trial: Trial) -> Trial:
    """The frames of a walk within 1 cm of the pelvis markers' highest point (mid-stance)."""
    markers = trial.markers
    present = [markers.index(p) for p in ("LASI", "RASI") if p in markers.labels]
    if not present:
        return trial
    z = _mean_z(markers.positions_m[:, present, 2])
    if not np.isfinite(z).any():
        return trial
    keep = np.flatnonzero(z >= np.nanmax(z) - 0.01)
    frames = replace(markers, positions_m=markers.positions_m[keep])
    return replace(trial, markers=frames)


def height_from_markers(static: Trial, source: str = "static markers") -> BodySizeEstimate | None:
    """Body height from a static trial's markers (module doc), or None without them.

    Given a walk (``source="walk markers"``), the frames where the pelvis is highest stand
    in for the static trial."""
    markers = static.markers
    for labels, ratio, name in (*_HEIGHT_RATIOS, (("LASI", "RASI"), _ASIS_RATIO, "ASIS")):
        present = [label for label in labels if label in markers.labels]
        if not present:
            continue
        per_frame = _mean_z(markers.positions_m[:, [markers.index(p) for p in present], 2])
        per_frame = per_frame / ratio
        per_frame = per_frame[np.isfinite(per_frame)]
        if len(per_frame):
            return BodySizeEstimate(
                float(np.median(per_frame)),
                float(np.std(per_frame)),
                source,
                f"{name} height / {ratio}",
                len(per_frame),
            )
    return None


def check_walking(trial: Trial) -> None:
    """Refuse a trial in which the subject does not walk, saying what was checked.

    Raises:
        InputError: the pelvis markers (or, without them, all markers) travel less than
            :data:`MIN_WALK_DISTANCE_M` horizontally over the trial; the message gives the
            distance, the duration, the largest frame-to-frame marker step and the markers'
            span (a body's 1-2 m says the length unit is right).
    """
    markers = trial.markers
    present = [label for label in _PELVIS if label in markers.labels]
    columns = [markers.index(p) for p in present] or list(range(len(markers.labels)))
    with np.errstate(all="ignore"):
        centre = np.nanmean(markers.positions_m[:, columns, :2], axis=1)
        steps = np.linalg.norm(np.diff(markers.positions_m, axis=0), axis=2)
    finite = np.isfinite(centre).all(axis=1)
    travel = float(np.linalg.norm(np.ptp(centre[finite], axis=0))) if finite.any() else 0.0
    if travel >= MIN_WALK_DISTANCE_M:
        return
    largest = float(np.nanmax(steps)) if np.isfinite(steps).any() else 0.0
    still = largest < 1e-4
    finite = np.isfinite(markers.positions_m).all(axis=2)
    spans = [
        np.linalg.norm(np.ptp(markers.positions_m[k][finite[k]], axis=0))
        for k in range(markers.n_frames)
        if finite[k].sum() >= 2
    ]
    span = float(np.median(spans)) if spans else 0.0
    unit = "" if trial.frame is None else f" in the file's unit {trial.frame.length_unit!r}"
    what = "the pelvis markers" if present else "the markers"
    raise InputError(
        "markers",
        f"not a walking trial: {what} travel {travel:.3g} m horizontally over "
        f"{markers.n_frames / markers.rate_hz:.3g} s (a walk needs at least "
        f"{MIN_WALK_DISTANCE_M} m) and no marker moves more than {largest:.3g} m from one "
        "frame to the next"
        + (
            ": the coordinates are constant, as in a static pose or a file whose values were "
            "not scaled (check POINT:UNITS and POINT:SCALE)"
            if still
            else f"; the markers span {span:.3g} m per frame{unit}, a body's size, so the "
            "units are right and this is a static or non-walking trial"
        ),
        "give a walking trial (the subject crossing the capture volume)",
        trial.source,
    )


@dataclass(frozen=True)
class BodySize:
    """The subject's mass [kg] and height [m], and where each came from (``"given"``,
    ``"file"``, ``"force plates"``, ``"static markers"``); the estimates when found in the
    data."""

    mass_kg: float
    height_m: float
    mass_source: str
    height_source: str
    mass_estimate: BodySizeEstimate | None = None
    height_estimate: BodySizeEstimate | None = None
    #: what the plates weigh where the mass was given or stored (None: no plate weighs)
    mass_check: BodySizeEstimate | None = None

    @property
    def mass_check_percent(self) -> float | None:
        """How far the plates' mass lies from the mass used [% of it] (None: no check)."""
        if self.mass_check is None:
            return None
        return 100.0 * (self.mass_check.value - self.mass_kg) / self.mass_kg

    def mass_note(self) -> str | None:
        """A warning when the plates weigh the subject more than ``MASS_CHECK_PERCENT`` and
        twice their spread away from the given or stored mass, else None."""
        percent, check = self.mass_check_percent, self.mass_check
        if percent is None or abs(percent) <= MASS_CHECK_PERCENT:
            return None
        if abs(check.value - self.mass_kg) <= 2 * check.spread:
            return None
        return (
            f"the {self.mass_source} mass is {self.mass_kg:.4g} kg but the force plates weigh "
            f"{check.value:.4g} ± {check.spread:.2g} kg ({check.method}), {percent:+.1f} %; "
            "the forces in body weights use the former (give --mass to choose)"
        )

    def describe(self) -> str:
        mass = (
            self.mass_estimate.describe("kg")
            if self.mass_estimate
            else f"{self.mass_kg:.4g} kg ({self.mass_source})"
        )
        height = (
            self.height_estimate.describe("m")
            if self.height_estimate
            else f"{self.height_m:.4g} m ({self.height_source})"
        )
        return f"body mass {mass}; height {height}"

    def to_dict(self) -> dict:
        return {
            "mass_kg": self.mass_kg,
            "mass_source": self.mass_source,
            "mass_estimate": None if self.mass_estimate is None else self.mass_estimate.to_dict(),
            "height_m": self.height_m,
            "height_source": self.height_source,
            "height_estimate": None
            if self.height_estimate is None
            else self.height_estimate.to_dict(),
            "mass_check": None
            if self.mass_check is None
            else {**self.mass_check.to_dict(), "difference_percent": self.mass_check_percent},
        }


def body_size(
    trial: Trial,
    static: Trial | None = None,
    mass_kg: float | None = None,
    height_m: float | None = None,
) -> BodySize:
    """The subject's mass and height: given, else stored in the static or the walking trial's
    file, else the mass the plates weigh (the static trial's quiet standing first, then the
    walk) and the height from the static trial's markers (module doc).

    Raises:
        InputError: neither given, stored nor found; naming the option to give.
    """
    trials = [t for t in (static, trial) if t is not None]
    mass, mass_source, mass_estimate = mass_kg, "given", None
    if mass is None:
        stored = next((t for t in trials if t.mass_kg is not None), None)
        if stored is not None:
            mass, mass_source = stored.mass_kg, stored.mass_source or "file"
    weighed = None
    for candidate in trials:
        weighed = mass_from_plates(candidate)
        if weighed is not None:
            break
    mass_check = None
    if mass is None and weighed is not None:
        mass, mass_source, mass_estimate = weighed.value, "force plates", weighed
    elif weighed is not None:
        mass_check = weighed
    height, height_source, height_estimate = height_m, "given", None
    if height is None:
        stored = next((t for t in trials if t.height_m is not None), None)
        if stored is not None:
            height, height_source = stored.height_m, stored.height_source or "file"
    if height is None and static is not None:
        height_estimate = height_from_markers(static)
        if height_estimate is not None:
            height, height_source = height_estimate.value, "static markers"
    if height is None and static is None:
        height_estimate = height_from_markers(_standing(trial), "walk markers")
        if height_estimate is not None:
            height, height_source = height_estimate.value, "walk markers"
    for name, value, flag, why in (
        ("mass", mass, "--mass KG", "and no force plate weighs the subject"),
        ("height", height, "--height M", "and its markers do not show it"),
    ):
        if value is None:
            raise InputError(
                name,
                f"the recording stores no subject {name} {why}",
                f"give {flag}",
                trial.source,
            )
    return BodySize(
        mass, height, mass_source, height_source, mass_estimate, height_estimate, mass_check
    )
