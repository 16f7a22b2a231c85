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


#: A 50 ms block of a plate's vertical force whose standard deviation is under this [N] is
#: quiet (no foot moving on the plate).
UNLOADED_NOISE_N = 3.0
#: The quiet blocks within this [N] of the lowest quiet level are the unloaded plate.
UNLOADED_BAND_N = 5.0
#: A lowest quiet level farther than this [N] from zero is a load (a subject standing on the
#: plate throughout), not an offset.
MAX_OFFSET_N = 150.0
#: At least this long [s] of unloaded samples is needed to measure an offset.
MIN_UNLOADED_S = 0.2


def unloaded_samples(vertical_n: np.ndarray, rate_hz: float) -> np.ndarray | None:
    """The samples in which nothing stands on a plate, from its vertical force alone, or None
    when the record does not show them.

    The record is cut in 50 ms blocks; the quiet ones (standard deviation under
    :data:`UNLOADED_NOISE_N`) within :data:`UNLOADED_BAND_N` of the lowest quiet mean are the
    unloaded plate, provided that level is within :data:`MAX_OFFSET_N` of zero and they last
    :data:`MIN_UNLOADED_S` or more, less the block on each side of a loaded stretch (where a
    contact's first or last newtons may lie). Their mean is the plate's zero offset, which a reader
    removes where the file's ``FORCE_PLATFORM:ZERO`` was not applied.
    """
    values = np.asarray(vertical_n, dtype=float)
    block = max(int(round(0.05 * rate_hz)), 2)
    n_blocks = len(values) // block
    if n_blocks == 0:
        return None
    blocks = values[: n_blocks * block].reshape(n_blocks, block)
    finite = np.isfinite(blocks).all(axis=1)
    with np.errstate(invalid="ignore"):
        quiet = finite & (np.std(blocks, axis=1) < UNLOADED_NOISE_N)
    if not quiet.any():
        return None
    means = blocks.mean(axis=1)
    level = float(means[quiet].min())
    unloaded_blocks = quiet & (np.abs(means - level) < UNLOADED_BAND_N)
    padded = np.concatenate([[True], unloaded_blocks, [True]])
    unloaded_blocks &= padded[:-2] & padded[2:]  # not next to a loaded block
    if abs(level) > MAX_OFFSET_N or unloaded_blocks.sum() * block < MIN_UNLOADED_S * rate_hz:
        return None
    mask = np.zeros(len(values), dtype=bool)
    mask[: n_blocks * block] = np.repeat(unloaded_blocks, block)
    return mask
