"""Node times of a chain of phases with free durations: the derivatives of time-dependent terms
exact however many durations a node time depends on (a multi-stride reconstruction is such a
chain: 8 phases a stride)."""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from humoc.ocp import (
    FreeDuration,
    Ipopt,
    LeastSquares,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
)
from humoc.ocp.hessian import _linear_map, constraint_jacobian, lagrangian_hessian
from humoc.ocp.transcription.variables import NodeTerm, PhaseVariables

from ocp_models import point_mass_1d

#: Angular frequency [rad/s] of the tracked reference sin(OMEGA t).
OMEGA = 3.0


def phase_chain(phases: int) -> OptimalControlProblem:
    """``phases`` phases of a mass on a line, each of free duration in [0.05, 0.2] s, tracking
    x = sin(OMEGA t) at every node (a reference of absolute time, as a gait reconstruction
    tracks its inverse kinematics), starting at rest at x = 0."""
    model = point_mass_1d()
    problem = OptimalControlProblem()
    for k in range(phases):
        name = f"p{k}"
        problem.add_phase(Phase(name, model, intervals=2, duration=FreeDuration(0.1, 0.05, 0.2)))
        problem.add_objective(
            f"track/{name}",
            LeastSquares(lambda n: ca.vertcat(n.q - ca.sin(OMEGA * n.t), 0.05 * n.tau), name),
        )
    problem.add_constraint("rest", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "p0", "start"))
    return problem


def _lagrangian_gradient(transcription):
    nlp = transcription.nlp
    x, g = nlp["x"], nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    lagrangian = lam_f * nlp["f"] + ca.dot(lam_g, g)
    return ca.Function("gradient", [x, lam_f, lam_g], [ca.gradient(lagrangian, x)])


def test_structured_hessian_matches_central_differences_of_the_gradient_with_many_durations():
    """With nine phases the last node times depend on eight free durations (through the
    start times): the node-structured Hessian equals central differences (step 1e-5) of the
    reverse-mode gradient of the Lagrangian, entry by entry, duration rows included; the
    constraint Jacobian equals central differences of the constraints."""
    transcription = phase_chain(9).transcribe()
    nlp = transcription.nlp
    rng = np.random.default_rng(11)
    point = nlp["x0"] + 0.1 * rng.normal(size=nlp["x0"].size)
    multipliers = rng.normal(size=nlp["g"].numel())
    gradient = _lagrangian_gradient(transcription)
    step = 1e-5
    columns = []
    for k in range(point.size):
        e = np.zeros(point.size)
        e[k] = step
        plus = np.asarray(gradient(point + e, 0.7, multipliers)).ravel()
        minus = np.asarray(gradient(point - e, 0.7, multipliers)).ravel()
        columns.append((plus - minus) / (2 * step))
    numeric = np.column_stack(columns)
    upper = lagrangian_hessian(transcription)(point, [], 0.7, multipliers)
    structured = np.asarray(ca.densify(upper))
    structured = structured + np.triu(structured, 1).T
    assert np.abs(structured).max() > 1.0  # the time terms have curvature to get wrong
    assert np.allclose(structured, numeric, atol=1e-6)

    constraints = ca.Function("g", [nlp["x"]], [nlp["g"]])
    numeric_j = np.column_stack(
        [
            (
                np.asarray(constraints(point + step * e)).ravel()
                - np.asarray(constraints(point - step * e)).ravel()
            )
            / (2 * step)
            for e in np.eye(point.size)
        ]
    )
    got_j = np.asarray(ca.densify(constraint_jacobian(transcription)(point, [])[1]))
    assert np.allclose(got_j, numeric_j, atol=1e-7)


def test_solved_chain_has_contiguous_node_times_from_zero():
    solution = phase_chain(5).solve(Ipopt())
    assert solution.success
    times = [phase.time for phase in solution.phases]
    assert times[0][0] == 0.0
    for before, after in zip(times, times[1:], strict=False):
        assert after[0] == pytest.approx(before[-1], abs=1e-9)
    total = sum(solution.durations.values())
    assert times[-1][-1] == pytest.approx(total, abs=1e-9)
    # the tracking objective at the solution, recomputed from the node times reported
    recomputed = sum(
        np.sum((p.q[0] - np.sin(OMEGA * p.time)) ** 2 + (0.05 * p.tau[0]) ** 2)
        for p in solution.phases
    )
    assert solution.objective == pytest.approx(recomputed, rel=1e-9)


def _deep_start(count: int):
    """A start time that is the sum of ``count`` symbols, and the duration symbol after it."""
    symbols = [ca.MX.sym(f"d{k}") for k in range(count + 1)]
    start = symbols[0]
    for s in symbols[1:-1]:
        start = start + s
    return ca.vertcat(*symbols), start, symbols[-1]


def test_node_times_have_the_exact_jacobian_when_the_start_sums_many_symbols():
    """d t_k / d d_j = 1 for every earlier duration j and d t_k / d d = s_k for the phase's
    own, at every node. CasADi 3.8's Jacobian of ``scalar + row`` keeps the scalar's
    dependencies in the first column only when it is taken in reverse mode (here: a start
    summing twelve symbols, three nodes), which :meth:`PhaseVariables.times` avoids."""
    x, start, duration = _deep_start(12)
    fractions = np.array([0.0, 0.5, 1.0])
    times = PhaseVariables.times(SimpleNamespace(start_time=start, duration=duration), fractions)
    jacobian = ca.Function("j", [x], [ca.jacobian(ca.vec(times), x)])(np.zeros(x.numel()))
    expected = np.column_stack([np.ones((3, 12)), fractions])
    assert np.array_equal(np.asarray(ca.densify(jacobian)), expected)


def test_a_node_term_whose_argument_map_is_wrong_is_refused():
    """The broadcast sum that CasADi differentiates wrongly (previous test) is caught when the
    node derivatives are assembled, instead of giving a silently wrong Hessian."""
    x, start, duration = _deep_start(8)
    broadcast = start + duration * ca.DM(np.linspace(0.0, 1.0, 3)).T
    t = ca.SX.sym("t")
    term = NodeTerm(ca.Function("square", [t], [t**2]), [broadcast], 3)
    with pytest.raises(RuntimeError, match="does not reproduce them"):
        _linear_map(term, x)


def test_hessian_grows_linearly_with_the_phases_of_free_duration():
    """Each phase's start is a variable tied to the previous phase's end by one linear row,
    so a node's time depends on its own phase's start and duration only: the Hessian's
    nonzeros grow by the same count with every phase (with the start a sum of the earlier
    durations they grew with the square of the phases: each node coupling them all), and
    one row per phase after the first ties the starts."""
    counts = []
    for phases in (4, 8, 12):
        transcription = phase_chain(phases).transcribe()
        hessian = lagrangian_hessian(transcription)
        counts.append(hessian.sparsity_out(0).nnz())
        ties = [b for b in transcription.constraint_blocks if b.name.startswith("start_time/")]
        assert len(ties) == phases - 1
    assert counts[2] - counts[1] == counts[1] - counts[0]
    assert counts[1] < 2.1 * counts[0]
