"""The tracking reference's second derivative against a motion whose accelerations are known.

In single support the vertical ground force is m (g + z''_com), so the reference's
accelerations are what its tracking hands the dynamics. A cosine series has zero slope at both
ends of its window; around a linear trend it cannot follow a motion whose slope there differs
from the chord's, and its second derivative rings near the ends. Around the cubic Hermite trend
(the motion's own end slopes) it converges over the whole window.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.ocp import codegen
from humoc.studies.gait_reconstruction.reference import (
    Reference,
    ReferenceTrend,
    _end_slope,
)
from humoc.studies.gait_reconstruction.settings import ReconstructionSettings

STRIDE_S = 1.1
#: (amplitude [rad], harmonic of the stride, phase [rad]): a gait-like joint angle
HARMONICS = ((0.3, 1, 0.4), (0.1, 2, 1.0), (0.03, 5, 2.0))


def _angle(t):
    return sum(a * np.sin(2 * np.pi * k * t / STRIDE_S + p) for a, k, p in HARMONICS)


def _acceleration(t):
    return sum(
        -a * (2 * np.pi * k / STRIDE_S) ** 2 * np.sin(2 * np.pi * k * t / STRIDE_S + p)
        for a, k, p in HARMONICS
    )


@pytest.fixture(scope="module")
def sampled():
    time_s = np.arange(0.0, 3.0, 0.01)  # 100 Hz, beyond the window on both sides
    q = np.column_stack([_angle(time_s), -2.0 * _angle(time_s) + 0.5])
    start, end = 0.95, 0.95 + STRIDE_S + 0.1
    return time_s, q, start, end


def test_hermite_reference_reproduces_the_known_acceleration(sampled):
    time_s, q, start, end = sampled
    x = np.linspace(start, end, 601)
    amplitude = np.abs(_acceleration(x)).max()  # 37.7 rad/s^2
    hermite = Reference.fit(time_s, q, start, end, 40, ReferenceTrend.HERMITE)
    linear = Reference.fit(time_s, q, start, end, 40, ReferenceTrend.LINEAR)
    inner = (x > start + 0.05) & (x < end - 0.05)  # the stride itself
    for reference in (hermite, linear):
        np.testing.assert_allclose(reference(x)[:, 1], -2 * _angle(x) + 0.5, atol=0.03)
    error = np.abs(hermite.acceleration(x)[:, 0] - _acceleration(x))
    assert error[inner].max() < 0.03 * amplitude
    assert error.max() < 0.15 * amplitude  # at the padded ends of the window
    # the second column is the first times -2: the fit is linear in the samples
    np.testing.assert_allclose(
        hermite.acceleration(x)[:, 1], -2 * hermite.acceleration(x)[:, 0], atol=1e-9
    )
    # around the chord the series rings near the ends: off by more than the amplitude at
    # the window's ends, by a third of it within the stride (30 times the Hermite's error)
    ringing = np.abs(linear.acceleration(x)[:, 0] - _acceleration(x))
    assert ringing.max() > 5 * amplitude
    assert ringing[inner].max() > 0.3 * amplitude


def test_end_slope_is_exact_for_a_cubic():
    time_s = np.arange(0.0, 1.0, 0.01)
    q = (1.0 - 2.0 * time_s + 3.0 * time_s**2 - 4.0 * time_s**3)[:, None]
    for at in (0.5, 0.0, 0.99):  # centred, and one-sided at either end of the record
        slope = -2.0 + 6.0 * at - 12.0 * at**2
        np.testing.assert_allclose(_end_slope(time_s, q, at), [slope], atol=1e-9)


def test_hermite_trend_has_the_motion_end_slopes(sampled):
    time_s, q, start, end = sampled
    reference = Reference.fit(time_s, q, start, end, 40, "hermite")
    h = 1e-5
    for at in (start, end):
        numeric = (reference(at + h) - reference(at - h))[0] / (2 * h)
        exact = np.array([1.0, -2.0]) * sum(
            a * 2 * np.pi * k / STRIDE_S * np.cos(2 * np.pi * k * at / STRIDE_S + p)
            for a, k, p in HARMONICS
        )
        np.testing.assert_allclose(numeric, exact, rtol=0.02, atol=0.02)


def _function(reference: Reference) -> ca.Function:
    t = ca.SX.sym("t")
    return ca.Function("reference", [t], [reference(t), reference.acceleration(t)])


def test_symbolic_hermite_reference_equals_numeric_and_keeps_its_structure(sampled):
    time_s, q, start, end = sampled
    reference = Reference.fit(time_s, q, start, end, 40, ReferenceTrend.HERMITE)
    function = _function(reference)
    times = np.linspace(start, end, 9)
    values = np.array([function(t)[0].full().ravel() for t in times])
    accelerations = np.array([function(t)[1].full().ravel() for t in times])
    np.testing.assert_allclose(values, reference(times), atol=1e-12)
    np.testing.assert_allclose(accelerations, reference.acceleration(times), atol=1e-9)
    still = q.copy()
    still[:, 0] = 0.0  # held at zero: every trend and cosine coefficient exactly 0
    degenerate = Reference.fit(time_s, still, start, end, 40, ReferenceTrend.HERMITE)
    assert np.all(degenerate.curvature[:, 0] == 0.0)
    keys = {codegen.lift_constants(_function(r)).key for r in (reference, degenerate)}
    assert len(keys) == 1


def test_unknown_reference_trend_is_refused():
    with pytest.raises(InputError, match="reference trend"):
        ReconstructionSettings(reference_trend="quintic")
    assert ReconstructionSettings(reference_trend="hermite").reference_trend is (
        ReferenceTrend.HERMITE
    )
