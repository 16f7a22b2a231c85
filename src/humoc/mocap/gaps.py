"""Gaps and noise in marker trajectories: cubic-spline gap filling, zero-lag low-pass filter.

Both functions return new :class:`MarkerTrajectories`; the readers never call them, so a
caller decides (``humoc ik`` fills, then filters).

* :func:`fill_gaps` fills a gap (a run of NaN frames between two recorded frames of one
  marker) of at most ``max_gap_s`` (default :data:`DEFAULT_MAX_GAP_S` = 0.1 s, i.e. 10 frames
  at 100 Hz, about a tenth of a stride) with a cubic spline through all recorded frames of
  that marker (not-a-knot ends). Longer gaps and gaps at the start or end stay NaN, so the
  inverse kinematics can weight those markers out (:func:`recorded_mask`).
* :func:`low_pass` applies a Butterworth filter forwards and backwards (zero lag) to each
  stretch of recorded frames separately; NaN stretches stay NaN. Two passes square the
  magnitude response, so the design cut-off is raised by Winter's correction (Winter, D. A.,
  *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009, sec. 3.4.4.3):
  ``tan(pi f_d / f_s) = tan(pi f_c / f_s) / (2**0.5 - 1)**(1 / (2 n))``, which puts the
  zero-lag filter's gain at exactly 1/sqrt(2) (-3 dB) at ``f_c``. The overall gain is
  ``1 / (1 + (tan(pi f / f_s) / tan(pi f_d / f_s))**(2 n))`` (:func:`zero_lag_gain`).
  The default cut-off, :data:`DEFAULT_CUTOFF_HZ` = 6 Hz with a 2nd-order design, is the one
  Winter's residual analysis gives for walking markers (Winter 2009, sec. 3.4.4.4) and the
  one most gait laboratories use.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import butter, sosfiltfilt

from humoc.errors import InputError
from humoc.mocap.trial import MarkerTrajectories

#: Longest gap [s] :func:`fill_gaps` fills by default.
DEFAULT_MAX_GAP_S = 0.1
#: Default cut-off [Hz] of :func:`low_pass` (gait markers, Winter 2009).
DEFAULT_CUTOFF_HZ = 6.0
#: Default order of each pass of :func:`low_pass`.
DEFAULT_ORDER = 2


def recorded_mask(markers: MarkerTrajectories) -> np.ndarray:
    """(n_frames, n_markers) True where a marker was recorded (not a gap)."""
    return ~np.isnan(markers.positions_m).any(axis=2)


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of each run of True in a 1-D boolean array."""
    padded = np.concatenate([[False], flags, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(int)))
    return list(zip(edges[::2], edges[1::2], strict=True))


def fill_gaps(
    markers: MarkerTrajectories, max_gap_s: float = DEFAULT_MAX_GAP_S
) -> MarkerTrajectories:
    """Fill gaps of at most ``max_gap_s`` [s] by cubic spline (module doc).

    A gap of ``k`` missing frames lasts ``k / rate_hz`` seconds.
    """
    if max_gap_s < 0:
        raise InputError("max_gap_s", f"{max_gap_s} is negative", "give a duration >= 0 s")
    longest = int(math.floor(max_gap_s * markers.rate_hz + 1e-9))
    positions = markers.positions_m.copy()
    frames = np.arange(markers.n_frames, dtype=float)
    for column in range(positions.shape[1]):
        missing = np.isnan(positions[:, column, :]).any(axis=1)
        recorded = np.flatnonzero(~missing)
        if len(recorded) < 4 or not missing.any():
            continue
        gaps = [
            (start, stop)
            for start, stop in _runs(missing)
            if start > 0 and stop < markers.n_frames and stop - start <= longest
        ]
        if not gaps:
            continue
        spline = CubicSpline(recorded, positions[recorded, column, :], axis=0)
        for start, stop in gaps:
            positions[start:stop, column, :] = spline(frames[start:stop])
    return replace(markers, positions_m=positions)


def design_cutoff_hz(cutoff_hz: float, rate_hz: float, order: int = DEFAULT_ORDER) -> float:
    """Cut-off of each pass so that the two-pass filter is at -3 dB at ``cutoff_hz``."""
    correction = (math.sqrt(2.0) - 1.0) ** (1.0 / (2 * order))
    warped = math.tan(math.pi * cutoff_hz / rate_hz) / correction
    return rate_hz / math.pi * math.atan(warped)


def zero_lag_gain(
    frequency_hz: np.ndarray | float, cutoff_hz: float, rate_hz: float, order: int = DEFAULT_ORDER
) -> np.ndarray:
    """Analytic amplitude gain of :func:`low_pass` at ``frequency_hz`` (module doc)."""
    design = design_cutoff_hz(cutoff_hz, rate_hz, order)
    ratio = np.tan(np.pi * np.asarray(frequency_hz) / rate_hz) / math.tan(
        math.pi * design / rate_hz
    )
    return 1.0 / (1.0 + ratio ** (2 * order))


def low_pass(
    markers: MarkerTrajectories,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    order: int = DEFAULT_ORDER,
) -> MarkerTrajectories:
    """Zero-lag Butterworth low-pass filter of every recorded stretch (module doc).

    Stretches too short for the filter's edge padding (fewer than ``3 * (2 * order + 1)``
    frames) are left unfiltered.
    """
    nyquist = 0.5 * markers.rate_hz
    if not 0 < cutoff_hz < nyquist:
        raise InputError(
            "cutoff_hz",
            f"{cutoff_hz:g} Hz for a {markers.rate_hz:g} Hz recording",
            f"give a cut-off between 0 and the Nyquist frequency {nyquist:g} Hz",
        )
    if order < 1:
        raise InputError("order", f"{order} is not a positive integer", "give 1, 2, 3, ...")
    sos = butter(
        order,
        design_cutoff_hz(cutoff_hz, markers.rate_hz, order),
        fs=markers.rate_hz,
        output="sos",
    )
    padding = 3 * (2 * len(sos) + 1)
    positions = markers.positions_m.copy()
    for column in range(positions.shape[1]):
        recorded = ~np.isnan(positions[:, column, :]).any(axis=1)
        positions[~recorded, column, :] = np.nan
        for start, stop in _runs(recorded):
            if stop - start > padding:
                positions[start:stop, column, :] = sosfiltfilt(
                    sos, positions[start:stop, column, :], axis=0
                )
    return replace(markers, positions_m=positions)
