"""Initial guesses for a phase's variables, resampled onto its nodes.

Every guess yields an array ``(size, n)`` for the ``n`` nodes (or control nodes) of a phase,
at normalised times ``s = 0 .. 1`` of the phase:

* :func:`constant`: the same value at every node.
* :func:`linear`: from ``start`` at s = 0 to ``end`` at s = 1.
* :func:`trajectory`: samples at given times (any spacing, any count), resampled by linear
  interpolation after mapping the sample times linearly onto the phase (first sample at
  s = 0, last at s = 1); a previous solution's phase is a trajectory too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humoc.errors import InputError


@dataclass(frozen=True)
class Guess:
    """Values ``(size, k)`` at normalised times ``s`` (k,) in [0, 1]."""

    s: np.ndarray
    values: np.ndarray

    def resample(self, size: int, n: int, what: str) -> np.ndarray:
        values = np.atleast_2d(np.asarray(self.values, dtype=float))
        if values.shape[0] != size:
            if values.shape[1] == size and values.shape[0] == len(self.s):
                values = values.T
            else:
                raise InputError(what, f"guess has {values.shape[0]} rows, needs {size}")
        if values.shape[1] == 1:
            return np.repeat(values, n, axis=1)
        grid = np.linspace(0.0, 1.0, n)
        return np.vstack([np.interp(grid, self.s, row) for row in values])


def constant(value) -> Guess:
    return Guess(np.array([0.0]), np.atleast_1d(np.asarray(value, dtype=float))[:, None])


def linear(start, end) -> Guess:
    start = np.atleast_1d(np.asarray(start, dtype=float))
    end = np.atleast_1d(np.asarray(end, dtype=float))
    return Guess(np.array([0.0, 1.0]), np.column_stack([start, end]))


def trajectory(times, values) -> Guess:
    """Samples ``values`` (size, k) at increasing ``times`` (k,), mapped onto the phase."""
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or len(times) < 2 or np.any(np.diff(times) <= 0):
        raise InputError("times", "need at least two strictly increasing sample times")
    return Guess((times - times[0]) / (times[-1] - times[0]), np.asarray(values, dtype=float))


def from_solution(phase_solution, variable: str) -> Guess:
    """The values of ``variable`` (``"q"``, ``"qdot"``, ``"tau"``, ...) in a solved phase,
    as a trajectory over that phase's normalised time (controls over their own nodes)."""
    values = np.asarray(getattr(phase_solution, variable), dtype=float)
    if values.ndim != 2 or values.shape[1] < 2:
        raise InputError(variable, f"phase {phase_solution.name} has no trajectory of it")
    return Guess(np.linspace(0.0, 1.0, values.shape[1]), values)
