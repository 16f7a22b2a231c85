"""Body mass from the force plates, body height from a static trial's markers, and the check
that a walking trial is one.

**Mass from the plates** (:func:`mass_from_plates`; g = ``STANDARD_GRAVITY_M_S2``):

* *Quiet standing*: the longest stretch of at least :data:`QUIET_WINDOW_S` in which the summed
  vertical plate force varies by less than :data:`QUIET_VARIATION` (coefficient of variation)
  and exceeds 200 N: m = mean(F_z) / g, spread = std(F_z) / g.
* Otherwise *plate-supported frames* of a walk: the frames in which every foot is either in
  swing or on a force plate (stance from the gait events of :func:`detect_gait_events`, on a
  plate from :func:`plate_contacts`). There the plates measure the whole support, so
  F_z = m (g + a_z) with a_z the vertical acceleration of the pelvis markers' mean (low-passed
  at 6 Hz; the pelvis stands for the centre of mass): m is the least-squares fit
  sum F_z (g + a_z) / sum (g + a_z)^2, the spread the standard deviation of the per-frame
  values F_z / (g + a_z).

**Height from a static trial** (:func:`height_from_markers`): the median height above the
floor (z = 0) of the head markers / 0.96, else C7 / 0.87, else the ASIS / 0.58 (ratios of the
recordings with a stored height; about 2 % for the head and C7, 5 % for the ASIS). Without a
static trial, the frames of the walk where the pelvis is highest (mid-stance, within 1 cm)
stand in for it (``"walk markers"``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from humoc.errors import InputError
from humoc.mocap.events import detect_gait_events, plate_contacts
from humoc.mocap.gaps import fill_gaps, low_pass
from humoc.mocap.plates import resample_force_plate
from humoc.mocap.trial import EventKind, Side, Trial
from humoc.model import STANDARD_GRAVITY_M_S2

QUIET_WINDOW_S = 0.5
QUIET_VARIATION = 0.02
#: Fewer plate-supported frames than this give no mass.
MIN_SUPPORTED_FRAMES = 10
#: A walking trial's pelvis must travel at least this far [m] (half a stride).
MIN_WALK_DISTANCE_M = 0.5
_PELVIS = ("LASI", "RASI", "LPSI", "RPSI", "SACR")
_HEIGHT_RATIOS = ((("LFHD", "RFHD", "LBHD", "RBHD"), 0.96, "head"), (("C7",), 0.87, "C7"))
_ASIS_RATIO = 0.58


@dataclass(frozen=True)
class BodySizeEstimate:
    """A body mass [kg] or height [m] found in the data, how, and its spread."""

    value: float
    spread: float
    source: str  # "force plates" or "static markers"
    method: str
    frames: int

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


def mass_from_plates(trial: Trial) -> BodySizeEstimate | None:
    """The body mass the plates weigh (module doc), or None when they cannot tell."""
    total = _plate_force(trial)
    if total is None:
        return None
    frames = _quiet(total, trial.markers.rate_hz)
    if frames is not None:
        values = total[frames] / STANDARD_GRAVITY_M_S2
        return BodySizeEstimate(
            float(values.mean()), float(values.std()), "force plates", "quiet standing", len(frames)
        )
    acceleration = _pelvis_acceleration(trial)
    if acceleration is None:
        return None
    use = _supported(trial) & np.isfinite(total) & np.isfinite(acceleration) & (total > 50.0)
    if use.sum() < MIN_SUPPORTED_FRAMES:
        return None
    load = STANDARD_GRAVITY_M_S2 + acceleration[use]
    mass = float(np.sum(total[use] * load) / np.sum(load * load))
    per_frame = total[use] / load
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
    if mass is None:
        for candidate in trials:
            mass_estimate = mass_from_plates(candidate)
            if mass_estimate is not None:
                mass, mass_source = mass_estimate.value, "force plates"
                break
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
    return BodySize(mass, height, mass_source, height_source, mass_estimate, height_estimate)
