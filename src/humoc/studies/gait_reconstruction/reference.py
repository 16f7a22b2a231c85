"""The inverse kinematics as a smooth function of time, the reference of the tracking.

Evaluated on a CasADi symbol, the reference's graph has the same structure whatever its
numbers: every coefficient enters through a product with ``coefficient + SHIFT`` and the sum
of those products is corrected by ``SHIFT`` times the sum of the basis functions. A coefficient
of exactly 0 or 1 (a trend slope of 0 where the inverse kinematics rests on a bound at both
ends of the window, a coordinate held constant) would otherwise be folded away by CasADi as it
builds the graph, and the compiled node derivatives (:mod:`humoc.ocp.codegen`), which are keyed
by structure, would differ from one trial to the next. The shift changes the value by rounding
only (about ``1e-16 * terms`` in the reference's units).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

#: Cosine terms of the reference per stride.
REFERENCE_TERMS = 40
#: Added to every coefficient in the symbolic graph and taken off again (module docstring):
#: a number no measured coefficient plus it equals 0, 1, -1 or 2 exactly.
SHIFT = 1.0 / math.pi


def _shifted(coefficients: np.ndarray, basis: list) -> ca.SX:
    """``coefficients.T @ basis`` (coefficients (m, n), basis m SX scalars) as a graph whose
    structure does not depend on the coefficients' values (module docstring)."""
    columns = ca.DM(coefficients + SHIFT).T  # (n, m), no entry CasADi simplifies
    stacked = ca.vertcat(*basis)
    return ca.mtimes(columns, stacked) - SHIFT * ca.sum1(stacked)


@dataclass(frozen=True)
class Reference:
    """q_ik(t) as a linear trend plus a cosine series over [start, end] (SX or numpy)."""

    start_s: float
    end_s: float
    offset: np.ndarray
    slope: np.ndarray
    coefficients: np.ndarray  # (terms, nq)

    @classmethod
    def fit(cls, time_s, q, start_s, end_s, terms: int = REFERENCE_TERMS) -> Reference:
        inside = (time_s >= start_s - 1e-9) & (time_s <= end_s + 1e-9)
        t, values = time_s[inside], q[inside]
        span = end_s - start_s
        slope = (values[-1] - values[0]) / (t[-1] - t[0])
        offset = values[0] - slope * (t[0] - start_s)
        detrended = values - offset - np.outer(t - start_s, slope)
        terms = min(terms, max(2, len(t) // 2))
        basis = np.cos(np.outer((t - start_s) / span, np.arange(terms)) * np.pi)
        coefficients = np.linalg.lstsq(basis, detrended, rcond=None)[0]
        return cls(start_s, end_s, offset, slope, coefficients)

    def __call__(self, t):
        """Reference at absolute time(s) ``t``: (nq,) numpy, or an SX column for SX ``t``."""
        s = (t - self.start_s) / (self.end_s - self.start_s)
        k = np.arange(self.coefficients.shape[0])
        if isinstance(t, ca.SX | ca.MX):
            # rows: the constant (offset and the k = 0 cosine), the slope, the cosines k >= 1
            constant = self.offset + self.coefficients[0]
            rows = np.vstack([constant, self.slope, self.coefficients[1:]])
            basis = [ca.SX(1.0) if isinstance(t, ca.SX) else ca.MX(1.0), t - self.start_s]
            basis += [ca.cos(np.pi * j * s) for j in k[1:]]
            return _shifted(rows, basis)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        basis = np.cos(np.outer((t - self.start_s) / (self.end_s - self.start_s), k) * np.pi)
        return self.offset + np.outer(t - self.start_s, self.slope) + basis @ self.coefficients

    def acceleration(self, t):
        """Second time derivative of the reference (SX column or (n, nq) numpy)."""
        span = self.end_s - self.start_s
        s = (t - self.start_s) / span
        k = np.arange(self.coefficients.shape[0])
        factor = -((np.pi * k / span) ** 2)
        if isinstance(t, ca.SX | ca.MX):
            basis = [f * ca.cos(np.pi * j * s) for j, f in zip(k[1:], factor[1:], strict=True)]
            return _shifted(self.coefficients[1:], basis)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        basis = np.cos(np.outer((t - self.start_s) / span, k) * np.pi) * factor
        return basis @ self.coefficients
