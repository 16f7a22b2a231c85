"""fatrop on the stage-ordered NLP reproduces IPOPT's solutions of the analytic cases."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from humoc.ocp import (
    Fatrop,
    FreeDuration,
    FreeJump,
    Ipopt,
    Lagrange,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    SharedParameter,
)
from humoc.ocp.staging import stage_order
from test_ocp import mass_design_problem, rest_to_rest

from ocp_models import falling_ball_problem, pendulum_swing_up_problem, point_mass_1d


@pytest.fixture(scope="module")
def mass_1d():
    return point_mass_1d()


def both(build, formulation=None):
    interior = build().solve(Ipopt(), formulation=formulation)
    structured = build().solve(Fatrop(), formulation=formulation)
    assert interior.success and structured.success, structured.status
    return interior, structured


@pytest.mark.parametrize(
    "formulation, controls",
    [
        ("implicit", "piecewise_linear"),
        ("implicit", "piecewise_constant"),
        ("implicit_simpson", "piecewise_linear"),
        ("explicit_rk4", "piecewise_linear"),
    ],
)
def test_double_integrator_matches_ipopt_and_the_closed_form(mass_1d, formulation, controls):
    """min int u^2, x: 0 -> 1 at rest in 1 s: x = 3t^2 - 2t^3 (Simpson: cost exactly 12)."""
    interior, structured = both(
        lambda: rest_to_rest(mass_1d, 0.0, 1.0, controls=controls), formulation
    )
    a, b = interior.phase("move"), structured.phase("move")
    assert structured.objective == pytest.approx(interior.objective, rel=1e-9)
    assert np.allclose(b.q, a.q, atol=1e-8) and np.allclose(b.tau, a.tau, atol=1e-6)
    assert np.allclose(b.q[0], 3 * b.time**2 - 2 * b.time**3, atol=2e-3)
    if formulation == "implicit_simpson":
        assert structured.objective == pytest.approx(12.0, rel=1e-9)


def test_pendulum_swing_up_with_free_duration_matches_ipopt():
    interior, structured = both(pendulum_swing_up_problem)
    assert structured.durations["swing"] == pytest.approx(interior.durations["swing"], abs=1e-5)
    assert structured.objective == pytest.approx(interior.objective, rel=1e-6)
    assert np.allclose(structured.phase("swing").q, interior.phase("swing").q, atol=1e-4)
    assert np.all(np.abs(structured.phase("swing").tau) <= 4.0 + 1e-6)


def test_impact_transition_matches_ipopt_and_newtons_law():
    """A ball dropped from 1 m at 2 m/s hits the ground: restitution 0.5, impulse 1.5 m v."""
    g, fall = 9.81, np.sqrt(2 / 9.81)

    interior, structured = both(lambda: falling_ball_problem(0.5))
    after = structured.phase("rise").qdot[:, 0]
    assert after == pytest.approx([2.0, 0.5 * g * fall], rel=1e-9)
    assert structured.impulses["fall->rise"][0] == pytest.approx(1.5 * g * fall, rel=1e-9)
    assert np.allclose(structured.phase("rise").q, interior.phase("rise").q, atol=1e-9)


def test_two_free_durations_match_the_analytic_switch(mass_1d):
    def build():
        problem = OptimalControlProblem()
        for name in ("first", "second"):
            problem.add_phase(Phase(name, mass_1d, 30, FreeDuration(0.5, 0.05, 0.95)))
        problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
        problem.add_constraint(
            "start", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "first", "start")
        )
        problem.add_constraint("switch", NodeConstraint(lambda n: n.q - 0.2, "first", "end"))
        problem.add_constraint(
            "end",
            NodeConstraint(lambda n: ca.vertcat(n.q - 1, n.qdot, n.t - 1), "second", "end"),
        )
        return problem

    interior, structured = both(build)
    expected = brentq(lambda t: 3 * t**2 - 2 * t**3 - 0.2, 0.0, 0.5)
    assert structured.durations["first"] == pytest.approx(expected, abs=2e-3)
    assert structured.durations["first"] == pytest.approx(interior.durations["first"], abs=1e-8)
    assert sum(structured.durations.values()) == pytest.approx(1.0, abs=1e-9)


def test_shared_and_model_parameters_reach_their_analytic_values(mass_1d):
    def build():
        problem = OptimalControlProblem()
        problem.add_parameter(SharedParameter("via", initial=1.0, lower=-5, upper=5))
        problem.add_phase(Phase("one", mass_1d, intervals=20, duration=1.0))
        problem.add_phase(Phase("two", mass_1d, intervals=20, duration=2.0), FreeJump())
        problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
        for name, phase, node, target in (
            ("one_start", "one", "start", lambda n: 0.0),
            ("one_end", "one", "end", lambda n: n.parameters["via"]),
            ("two_start", "two", "start", lambda n: n.parameters["via"]),
            ("two_end", "two", "end", lambda n: 2.0),
        ):
            problem.add_constraint(
                name,
                NodeConstraint(lambda n, t=target: ca.vertcat(n.q - t(n), n.qdot), phase, node),
            )
        return problem

    _, structured = both(build)
    assert structured.parameters["via"][0] == pytest.approx(2 / 9, abs=1e-8)
    _, design = both(mass_design_problem, "implicit_simpson")
    assert design.parameters["mass"][0] == pytest.approx(1.0, abs=1e-7)


def test_stage_order_is_a_permutation_with_consistent_copies(mass_1d):
    """The staged NLP evaluated at the expanded point equals the transcription's NLP, row for
    row; the stage sizes add up; each gap row reads the next state with coefficient 1."""
    problem = mass_design_problem()
    transcription = problem.transcribe("implicit")
    staged = stage_order(transcription)
    nlp = transcription.nlp
    assert sum(staged.nx) + sum(staged.nu) == staged.x.numel()
    assert sum(staged.ng) + sum(staged.nx[1:]) == staged.g.numel()
    point = nlp["x0"] + 0.3 * np.random.default_rng(1).normal(size=nlp["x0"].size)
    original = ca.Function("o", [nlp["x"]], [nlp["f"], nlp["g"]])(point)
    expanded = staged.expand(point)
    assert np.array_equal(expanded[staged.original], point)
    values = ca.Function("s", [staged.x], [staged.f, staged.g])(expanded)
    assert float(values[0]) == pytest.approx(float(original[0]), rel=1e-12)
    g = np.asarray(values[1]).ravel()
    assert np.allclose(g[staged.row], np.asarray(original[1]).ravel(), atol=1e-12)
    extra = np.setdiff1d(np.arange(g.size), staged.row)
    assert np.allclose(g[extra], 0.0)  # the copies' gaps close at the expanded point
