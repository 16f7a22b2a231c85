"""The inverse kinematics as a smooth function of time, the reference of the tracking."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

#: Cosine terms of the reference per stride.
REFERENCE_TERMS = 40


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
            basis = ca.vertcat(*[ca.cos(np.pi * j * s) for j in k])
            return (
                ca.DM(self.offset)
                + ca.DM(self.slope) * (t - self.start_s)
                + ca.mtimes(ca.DM(self.coefficients).T, basis)
            )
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
            basis = ca.vertcat(*[f * ca.cos(np.pi * j * s) for j, f in zip(k, factor, strict=True)])
            return ca.mtimes(ca.DM(self.coefficients).T, basis)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        basis = np.cos(np.outer((t - self.start_s) / span, k) * np.pi) * factor
        return basis @ self.coefficients
