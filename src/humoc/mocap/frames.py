"""Detecting a recording's up axis and direction of progression; the rotation to humoc's frame.

The internal frame (:mod:`humoc.mocap.trial`) has z up, x along the walking (or facing)
direction and y to the subject's left. A lab frame is assumed to have its axes along those
directions up to sign and order (the usual case: Vicon Z up, OpenSim Y up); the rotation is the
signed permutation that maps them, always proper (det = +1).

Detection, in order of preference (labels are humoc/Plug-in-Gait labels after renaming):

* **Up axis.** (1) The mean vector from the foot markers (HEE, TOE, ANK) to the pelvis
  markers (ASI, PSI, SACR): its largest component and sign. (2) Otherwise the mean direction
  of the ground-reaction force on the subject, where the plates are loaded (> 50 N). (3)
  Otherwise the axis along which the markers spread most in a frame (median over frames), the
  sign of the markers' mean coordinate on it (the floor is at or near 0 in labs).
* **Walking axis.** (1) The horizontal axis with the largest net displacement of the pelvis
  centre (mean of the pelvis markers, or of all markers) from its first to its last
  recorded position, when that displacement exceeds 0.5 m; its sign. (2) For a static or
  sit-to-stand trial (less progression): the facing direction ``left x up``, with ``left``
  the mean of left-minus-right marker pairs (LASI-RASI, LPSI-RPSI, LSHO-RSHO, LKNE-RKNE,
  LANK-RANK, LHEE-RHEE), snapped to the nearest horizontal axis. (3) Otherwise +x of the file,
  stated as such in :attr:`FrameConversion.walking_axis` (``"+x (assumed)"``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from humoc.errors import InputError
from humoc.mocap.marker_sets import FOOT_MARKERS, LEFT_RIGHT_PAIRS, PELVIS_MARKERS
from humoc.mocap.trial import FrameConversion

#: Plausible range [m] of the markers' spread in a frame (bounding-box diagonal).
BODY_SPAN_M = (0.1, 10.0)
#: Net pelvis displacement [m] above which a trial counts as walking.
MIN_PROGRESSION_M = 0.5
_AXES = "xyz"


def _axis_name(axis: int, sign: float) -> str:
    return ("+" if sign >= 0 else "-") + _AXES[axis]


def _unit(axis: int, sign: float) -> np.ndarray:
    vector = np.zeros(3)
    vector[axis] = 1.0 if sign >= 0 else -1.0
    return vector


def _mean_of(labels: Sequence[str], positions: np.ndarray, wanted: Sequence[str]):
    """Per-frame nan-mean of the wanted markers present, (n, 3), or None."""
    columns = [labels.index(w) for w in wanted if w in labels]
    if not columns:
        return None
    block = positions[:, columns, :]
    valid = ~np.isnan(block[..., 0])
    if not valid.any():
        return None
    count = valid.sum(axis=1)
    total = np.where(valid[..., None], block, 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count[:, None]
    mean[count == 0] = np.nan
    return mean


def detect_up_axis(
    labels: Sequence[str], positions_m: np.ndarray, forces_n: Sequence[np.ndarray] = ()
) -> tuple[int, float, str]:
    """(axis index, sign, how) of the file's up direction; see the module doc.

    Args:
        labels: humoc labels of the markers.
        positions_m: (n, m, 3) marker positions in the file's axes [m]; NaN gaps.
        forces_n: (k, 3) arrays of ground-reaction force on the subject, file axes [N].
    """
    pelvis = _mean_of(labels, positions_m, PELVIS_MARKERS)
    feet = _mean_of(labels, positions_m, FOOT_MARKERS)
    if pelvis is not None and feet is not None:
        vector = np.nanmean(pelvis - feet, axis=0)
        if np.all(np.isfinite(vector)) and np.linalg.norm(vector) > 0.2:
            axis = int(np.argmax(np.abs(vector)))
            return axis, float(np.sign(vector[axis])), "pelvis above feet"
    loaded = [f[np.linalg.norm(f, axis=1) > 50.0] for f in forces_n if len(f)]
    loaded = [f for f in loaded if len(f)]
    if loaded:
        vector = np.concatenate(loaded).mean(axis=0)
        axis = int(np.argmax(np.abs(vector)))
        return axis, float(np.sign(vector[axis])), "ground reaction force"
    with np.errstate(invalid="ignore"):
        spread = np.nanmedian(np.nanmax(positions_m, axis=1) - np.nanmin(positions_m, axis=1), 0)
    axis = int(np.nanargmax(spread))
    sign = float(np.sign(np.nanmean(positions_m[..., axis])) or 1.0)
    return axis, sign, "largest marker spread"


def detect_walking_axis(
    labels: Sequence[str], positions_m: np.ndarray, up_axis: int, up_sign: float
) -> tuple[int, float, str]:
    """(axis index, sign, how) of the direction of progression or facing; see the module doc."""
    horizontal = [a for a in range(3) if a != up_axis]
    centre = _mean_of(labels, positions_m, PELVIS_MARKERS)
    if centre is None:
        centre = _mean_of(labels, positions_m, labels)
    if centre is not None:
        valid = np.flatnonzero(~np.isnan(centre[:, 0]))
        if len(valid) >= 2:
            displacement = centre[valid[-1]] - centre[valid[0]]
            axis = max(horizontal, key=lambda a: abs(displacement[a]))
            if abs(displacement[axis]) > MIN_PROGRESSION_M:
                return axis, float(np.sign(displacement[axis])), "pelvis displacement"
    differences = []
    for left, right in LEFT_RIGHT_PAIRS:
        if left in labels and right in labels:
            difference = positions_m[:, labels.index(left)] - positions_m[:, labels.index(right)]
            differences.append(difference)
    if differences:
        left_vector = np.nanmean(np.concatenate(differences), axis=0)
        if np.all(np.isfinite(left_vector)):
            forward = np.cross(left_vector, _unit(up_axis, up_sign))
            axis = max(horizontal, key=lambda a: abs(forward[a]))
            if abs(forward[axis]) > 0:
                return axis, float(np.sign(forward[axis])), "facing (left-right markers)"
    return horizontal[0], 1.0, "assumed"


def frame_conversion(
    length_unit: str,
    scale: float,
    up: tuple[int, float],
    walking: tuple[int, float],
    walking_note: str = "",
) -> FrameConversion:
    """The proper rotation with rows (walking, left, up) in file axes: ``p_int = R @ p_file``."""
    forward = _unit(*walking)
    upward = _unit(*up)
    if abs(forward @ upward) > 0.5:
        raise ValueError("walking axis and up axis coincide")
    left = np.cross(upward, forward)
    rotation = np.vstack([forward, left, upward])
    walking_name = _axis_name(*walking) + (f" ({walking_note})" if walking_note else "")
    return FrameConversion(
        length_unit=length_unit,
        up_axis=_axis_name(*up),
        walking_axis=walking_name,
        scale=scale,
        rotation=rotation,
    )


def check_body_size(
    positions_m: np.ndarray, length_unit: str, source: str, field: str = "units"
) -> None:
    """Refuse markers whose spread says the file's length unit is wrong.

    The median over frames of the markers' bounding-box diagonal must lie within
    :data:`BODY_SPAN_M` (a human body's markers span about 1-2 m): metre values in a file
    that says mm span millimetres, millimetre values that say m span kilometres.

    Raises:
        InputError: the span is outside :data:`BODY_SPAN_M`.
    """
    finite = np.isfinite(positions_m).all(axis=2)
    counts = finite.sum(axis=1)
    frames = np.flatnonzero(counts >= 2)
    if not len(frames):
        return
    spans = [np.linalg.norm(np.ptp(positions_m[k][finite[k]], axis=0)) for k in frames]
    span = float(np.median(spans))
    low, high = BODY_SPAN_M
    if low <= span <= high:
        return
    likely = "m" if span < low else "mm"
    raise InputError(
        field,
        f"the markers span {span:.3g} m per frame with the file's unit {length_unit!r} (a "
        f"body spans about 1-2 m): the values look like {likely}",
        "correct the file's length unit (C3D POINT:UNITS, TRC Units) or export it again",
        source,
    )


def detect_frame(
    labels: Sequence[str],
    positions_m: np.ndarray,
    length_unit: str,
    scale: float,
    forces_n: Sequence[np.ndarray] = (),
) -> FrameConversion:
    """Detect up and walking axes (module doc) and build the :class:`FrameConversion`.

    ``positions_m`` are already scaled to metres but still in the file's axes.
    """
    up_axis, up_sign, _ = detect_up_axis(labels, positions_m, forces_n)
    walk_axis, walk_sign, how = detect_walking_axis(labels, positions_m, up_axis, up_sign)
    note = "assumed" if how == "assumed" else ""
    return frame_conversion(length_unit, scale, (up_axis, up_sign), (walk_axis, walk_sign), note)


def to_internal(vectors: np.ndarray, frame: FrameConversion, scale: float | None = None):
    """Apply ``p_int = R @ (scale * p_file)`` on the last axis of ``vectors`` (..., 3).

    A vector with a NaN or infinite component becomes NaN (as the product would make it),
    without numpy's invalid-value warning.
    """
    factor = frame.scale if scale is None else scale
    values = np.asarray(vectors, dtype=float)
    rotation = np.asarray(frame.rotation).T
    finite = np.isfinite(values).all(axis=-1)
    if finite.all():
        return factor * values @ rotation
    out = np.full(values.shape, np.nan)
    out[finite] = factor * values[finite] @ rotation
    return out
