"""Force-plate records at another rate: :func:`resample_force_plate`.

Readers keep plates at their own (analog) rate. For inverse kinematics or dynamics at the
marker frames, :func:`resample_force_plate` averages the samples within half a target
interval of each target time (a box filter, which keeps the impulse and removes most of the
noise above the target Nyquist frequency) and takes the centre of pressure as the
vertical-force-weighted mean of the loaded samples, so that it stays consistent with the
averaged force.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from humoc.errors import InputError
from humoc.mocap.trial import ForcePlateRecord

#: Vertical force [N] below which the resampled centre of pressure is NaN.
COP_THRESHOLD_N = 20.0


def _window_sums(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Sums of ``values[lower[i]:upper[i]]`` along axis 0, by cumulative sums."""
    cumulative = np.concatenate([np.zeros((1, *values.shape[1:])), np.cumsum(values, axis=0)])
    return cumulative[upper] - cumulative[lower]


def resample_force_plate(plate: ForcePlateRecord, time_s: np.ndarray) -> ForcePlateRecord:
    """The record at ``time_s`` (increasing, evenly spaced [s]; e.g. ``markers.time_s``).

    Each output sample is the mean over the input samples within half a step of it; samples
    whose window holds no input sample are NaN.
    """
    time_s = np.asarray(time_s, dtype=float)
    if time_s.ndim != 1 or len(time_s) < 2 or np.any(np.diff(time_s) <= 0):
        raise InputError("time_s", "not an increasing series of 2 or more times", "")
    half = 0.5 * np.median(np.diff(time_s))
    lower = np.searchsorted(plate.time_s, time_s - half, side="left")
    upper = np.searchsorted(plate.time_s, time_s + half, side="left")
    count = (upper - lower).astype(float)[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        force = _window_sums(plate.force_n, lower, upper) / count
        moment = _window_sums(plate.free_moment_nm, lower, upper) / count
        vertical = np.clip(plate.force_n[:, 2:3], 0.0, None)
        centre_raw = np.nan_to_num(plate.centre_of_pressure_m)
        loaded = (~np.isnan(plate.centre_of_pressure_m).any(axis=1))[:, None] * vertical
        weight = _window_sums(loaded, lower, upper)
        centre = _window_sums(centre_raw * loaded, lower, upper) / weight
    centre[(force[:, 2] < COP_THRESHOLD_N) | (weight[:, 0] <= 0)] = np.nan
    return replace(
        plate,
        time_s=time_s.copy(),
        force_n=force,
        centre_of_pressure_m=centre,
        free_moment_nm=moment,
    )
