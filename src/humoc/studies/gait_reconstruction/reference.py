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
from dataclasses import dataclass, field
from enum import StrEnum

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


class ReferenceTrend(StrEnum):
    """What the cosine series of :class:`Reference` is fitted around.

    ``linear``: the line through the window's first and last samples; the remainder's slopes
    at the ends are whatever the motion's are, which its cosine series (zero slope at both
    ends) cannot follow, so its second derivative rings within about 50 ms of each end.
    ``hermite``: the cubic through the same two samples whose slopes at the ends are the
    motion's own (a local cubic fit of the samples within ``END_SLOPE_HALF_WIDTH_S``);
    the remainder then has zero slope at both ends and its cosine series' second derivative
    converges everywhere (docs/reconstruction.md, "Single-support peaks").
    """

    LINEAR = "linear"
    HERMITE = "hermite"


#: Half width [s] of the samples about each end of the window whose quadratic fit gives the
#: motion's slope there (``ReferenceTrend.HERMITE``).
END_SLOPE_HALF_WIDTH_S = 0.04


def _end_slope(time_s: np.ndarray, q: np.ndarray, at_s: float) -> np.ndarray:
    """dq/dt at ``at_s`` from a least-squares cubic over the samples within
    ``END_SLOPE_HALF_WIDTH_S`` (one-sided where the record ends)."""
    near = np.abs(time_s - at_s) <= END_SLOPE_HALF_WIDTH_S + 1e-9
    if near.sum() < 5:
        near = np.argsort(np.abs(time_s - at_s))[:5]
    tau = time_s[near] - at_s
    design = np.column_stack([np.ones_like(tau), tau, tau**2, tau**3])
    return np.linalg.lstsq(design, q[near], rcond=None)[0][1]


@dataclass(frozen=True)
class Reference:
    """q_ik(t) as a trend (linear, or cubic with ``curvature``) plus a cosine series over
    [start, end] (SX or numpy); ``curvature`` (2, nq) holds the trend's coefficients of
    ``(t - start)^2`` and ``(t - start)^3`` (None: a linear trend)."""

    start_s: float
    end_s: float
    offset: np.ndarray
    slope: np.ndarray
    coefficients: np.ndarray  # (terms, nq)
    curvature: np.ndarray | None = field(default=None)

    @classmethod
    def fit(
        cls,
        time_s,
        q,
        start_s,
        end_s,
        terms: int = REFERENCE_TERMS,
        trend: ReferenceTrend = ReferenceTrend.LINEAR,
    ) -> Reference:
        """Least-squares fit of ``terms`` cosines to the samples of q (n, nq) on
        [start_s, end_s] around the ``trend`` (:class:`ReferenceTrend`); with fewer than
        ``2 * terms`` samples only half as many cosines as samples are fitted and the
        others are zero (the reference keeps ``terms`` cosines, so its graph's structure does
        not depend on the sampling rate)."""
        trend = ReferenceTrend(trend)
        time_s, q = np.asarray(time_s, dtype=float), np.asarray(q, dtype=float)
        inside = (time_s >= start_s - 1e-9) & (time_s <= end_s + 1e-9)
        t, values = time_s[inside], q[inside]
        span = end_s - start_s
        slope = (values[-1] - values[0]) / (t[-1] - t[0])
        offset = values[0] - slope * (t[0] - start_s)
        curvature = None
        tau = t - start_s
        detrended = values - offset - np.outer(tau, slope)
        if trend is ReferenceTrend.HERMITE:
            # the cubic with the chord's end values and the motion's end slopes (a, b: the
            # slopes' excess over the chord's) is chord + span * (a h10 + b h11), with
            # h10 = s^3 - 2 s^2 + s and h11 = s^3 - s^2 zero at both ends, s = tau / span
            a = _end_slope(time_s, q, start_s) - slope
            b = _end_slope(time_s, q, end_s) - slope
            curvature = np.vstack([-(2 * a + b) / span, (a + b) / span**2])
            detrended -= np.outer(tau, a) + np.outer(tau**2, curvature[0])
            detrended -= np.outer(tau**3, curvature[1])
            offset, slope = offset, slope + a
        fitted = min(terms, max(2, len(t) // 2))
        basis = np.cos(np.outer(tau / span, np.arange(fitted)) * np.pi)
        coefficients = np.zeros((max(terms, fitted), detrended.shape[1]))
        # a short or slowly sampled window fits fewer cosines (at most one per two samples);
        # the rest stay at zero, so that the graph has ``terms`` cosines whatever the rate
        coefficients[:fitted] = np.linalg.lstsq(basis, detrended, rcond=None)[0]
        return cls(start_s, end_s, offset, slope, coefficients, curvature)

    def __call__(self, t):
        """Reference at absolute time(s) ``t``: (nq,) numpy, or an SX column for SX ``t``."""
        s = (t - self.start_s) / (self.end_s - self.start_s)
        k = np.arange(self.coefficients.shape[0])
        if isinstance(t, ca.SX | ca.MX):
            # rows: the constant (offset and the k = 0 cosine), the slope, the cosines k >= 1
            constant = self.offset + self.coefficients[0]
            tau = t - self.start_s
            rows = [constant, self.slope]
            basis = [ca.SX(1.0) if isinstance(t, ca.SX) else ca.MX(1.0), tau]
            if self.curvature is not None:
                rows += [self.curvature[0], self.curvature[1]]
                basis += [tau**2, tau**3]
            basis += [ca.cos(np.pi * j * s) for j in k[1:]]
            return _shifted(np.vstack([*rows, self.coefficients[1:]]), basis)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = t - self.start_s
        basis = np.cos(np.outer(tau / (self.end_s - self.start_s), k) * np.pi)
        value = self.offset + np.outer(tau, self.slope) + basis @ self.coefficients
        if self.curvature is not None:
            value += np.outer(tau**2, self.curvature[0]) + np.outer(tau**3, self.curvature[1])
        return value

    def acceleration(self, t):
        """Second time derivative of the reference (SX column or (n, nq) numpy)."""
        span = self.end_s - self.start_s
        s = (t - self.start_s) / span
        k = np.arange(self.coefficients.shape[0])
        factor = -((np.pi * k / span) ** 2)
        if isinstance(t, ca.SX | ca.MX):
            basis = [f * ca.cos(np.pi * j * s) for j, f in zip(k[1:], factor[1:], strict=True)]
            rows = self.coefficients[1:]
            if self.curvature is not None:  # d2/dt2 of c2 tau^2 + c3 tau^3
                unit = ca.SX(1.0) if isinstance(t, ca.SX) else ca.MX(1.0)
                basis = [2.0 * unit, 6.0 * (t - self.start_s), *basis]
                rows = np.vstack([self.curvature, rows])
            return _shifted(rows, basis)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        basis = np.cos(np.outer((t - self.start_s) / span, k) * np.pi) * factor
        value = basis @ self.coefficients
        if self.curvature is not None:
            tau = t - self.start_s
            value += 2.0 * self.curvature[0] + np.outer(6.0 * tau, self.curvature[1])
        return value
