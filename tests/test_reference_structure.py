"""The tracking reference's symbolic graph has one structure whatever its numbers.

The compiled node derivatives are keyed by the structure of the node functions
(``humoc.ocp.codegen.lift_constants``); a reference whose trend slope or coefficients are
exactly 0 (a coordinate resting on a bound at both ends of the window, or held still) must
give the same key as any other, and the same values as the numeric evaluation.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from humoc.ocp import codegen
from humoc.studies.gait_reconstruction.reference import Reference


def _recorded_like(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    time_s = np.linspace(0.0, 1.2, 121)
    q = 0.01 * rng.normal(size=(time_s.size, 5)).cumsum(axis=0)
    return time_s, q


def _function(reference: Reference) -> ca.Function:
    t = ca.SX.sym("t")
    return ca.Function("reference", [t], [reference(t), reference.acceleration(t)])


def test_exact_zeros_and_ones_keep_the_structure():
    time_s, q = _recorded_like(0)
    degenerate = q.copy()
    degenerate[:, 1] = 0.3  # held still: slope and every cosine coefficient exactly 0
    # equal samples at the window's ends (a bound at both): slope exactly 0
    degenerate[:, 2] = 0.2 + 0.1 * np.sin(np.pi * (time_s - 0.1)) ** 2
    degenerate[:, 3] = 0.0  # at zero throughout: offset 0 as well
    degenerate[:, 4] = 1.0  # coefficients 1 and 0
    plain = Reference.fit(time_s, q, 0.1, 1.1)
    special = Reference.fit(time_s, degenerate, 0.1, 1.1)
    assert np.all(special.slope[[1, 2, 3]] == 0.0)
    assert np.all(special.coefficients[:, [1, 3]] == 0.0)
    keys = {codegen.lift_constants(_function(r)).key for r in (plain, special)}
    assert len(keys) == 1


def test_symbolic_reference_equals_the_numeric_one():
    time_s, q = _recorded_like(1)
    q[:, 0] = 0.25
    reference = Reference.fit(time_s, q, 0.1, 1.1)
    function = _function(reference)
    times = np.linspace(0.1, 1.1, 13)
    values = np.array([function(t)[0].full().ravel() for t in times])
    accelerations = np.array([function(t)[1].full().ravel() for t in times])
    np.testing.assert_allclose(values, reference(times), rtol=0, atol=1e-13)
    scale = np.abs(reference.acceleration(times)).max()
    np.testing.assert_allclose(
        accelerations, reference.acceleration(times), rtol=0, atol=1e-12 * scale
    )
    # the fit itself: the reference passes through the samples' smooth trend
    inside = (time_s >= 0.1) & (time_s <= 1.1)
    assert np.abs(reference(time_s[inside]) - q[inside]).max() < 0.02


def test_a_slowly_sampled_window_keeps_the_structure():
    """At 50 Hz a 1 s window has 51 samples, too few for 40 cosines: 25 are fitted and the
    others are zero, so the graph is that of a 100 Hz recording; the values are the fitted
    cosines' (the zero ones add nothing)."""
    time_s, q = _recorded_like(2)
    slow_time, slow_q = time_s[::2], q[::2]
    fast = Reference.fit(time_s, q, 0.1, 1.1)
    slow = Reference.fit(slow_time, slow_q, 0.1, 1.1)
    assert fast.coefficients.shape == slow.coefficients.shape == (40, 5)
    assert np.all(slow.coefficients[25:] == 0.0) and np.all(slow.coefficients[:25] != 0.0)
    keys = {codegen.lift_constants(_function(r)).key for r in (fast, slow)}
    assert len(keys) == 1
    fitted_only = Reference(
        slow.start_s, slow.end_s, slow.offset, slow.slope, slow.coefficients[:25]
    )
    times = np.linspace(0.1, 1.1, 7)
    np.testing.assert_array_equal(slow(times), fitted_only(times))
    values = np.array([_function(slow)(t)[0].full().ravel() for t in times])
    np.testing.assert_allclose(values, fitted_only(times), rtol=0, atol=1e-13)
