"""Benchmark: one-phase sit-to-stand of the planar 8-DoF elderly model (thesis §6.1).

The 50th-percentile elderly male (Table 6.3) rises from a seated pose (thighs horizontal,
trunk upright, zero velocity) to upright standing at rest in 1.5 s, minimising the squared
joint torques over 50 intervals. Every formulation and solver humoc offers is run beside the
naive baseline (explicit forward dynamics inside RK4, exact Hessian, no code generation), each
in a fresh process.

    .venv/bin/python benchmarks/sts_single_phase.py [case ...]
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from humoc.anthropometry import preset
from humoc.dynamics import ModelFunctions
from humoc.model import build_sts_model
from humoc.ocp import (
    Fatrop,
    Formulation,
    Ipopt,
    Lagrange,
    LeastSquares,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    Sqp,
    guess,
)

from harness import report, run_cases

INTERVALS = 50
DURATION_S = 1.5


def sitting_pose() -> np.ndarray:
    """Shank tilted 0.3 rad forward, thighs horizontal, pelvis and trunk upright."""
    ankle = 0.3
    knee = -np.pi / 2 - ankle
    hip = np.pi / 2
    return np.array([ankle, knee, hip, 0.0, 0.0, 0.0, 0.0, 0.0])


def build(least_squares: bool = False, acceleration_limit: float | None = None):
    model = ModelFunctions(build_sts_model(preset("elderly-male-p50")))
    problem = OptimalControlProblem()
    problem.add_phase(Phase("rise", model, intervals=INTERVALS, duration=DURATION_S))
    if least_squares:
        problem.add_objective(
            "torque", LeastSquares(lambda n: n.tau, "rise"), weight=DURATION_S / INTERVALS
        )
    else:
        problem.add_objective("torque", Lagrange(lambda n: ca.sumsqr(n.tau)))
    start = sitting_pose()
    problem.add_constraint(
        "sitting", NodeConstraint(lambda n: ca.vertcat(n.q - start, n.qdot), "rise", "start")
    )
    problem.add_constraint(
        "standing", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "rise", "end")
    )
    problem.set_initial_guess("rise", "q", guess.linear(start, np.zeros(8)))
    if acceleration_limit is not None:
        problem.set_bounds("rise", "qddot", -acceleration_limit, acceleration_limit)
    return problem


def _run(formulation, solver, least_squares=False, acceleration_limit=None) -> dict:
    solution = build(least_squares, acceleration_limit).solve(solver, formulation=formulation)
    return {
        "status": solution.status,
        "iterations": solution.iterations,
        "objective": solution.objective,
        "max_constraint_violation": solution.max_constraint_violation,
        "solve_s": solution.timings_s["solve"],
    }


def naive_baseline():
    return _run(Formulation.EXPLICIT_RK4, Ipopt(hessian="exact"))


def explicit_lbfgs():
    return _run(Formulation.EXPLICIT_RK4, Ipopt(hessian="limited-memory"))


def implicit_ipopt_exact():
    return _run(Formulation.IMPLICIT, Ipopt(hessian="exact"))


def implicit_simpson_ipopt_exact():
    """Dynamics at the nodes and interval midpoints (fourth order), 50 intervals."""
    return _run(Formulation.IMPLICIT_SIMPSON, Ipopt(hessian="exact"))


def implicit_simpson_bounded_accelerations():
    """As implicit_simpson_ipopt_exact with the joint accelerations within 150 rad/s^2, the
    bound the sit-to-stand study uses against node-to-node oscillations."""
    return _run(Formulation.IMPLICIT_SIMPSON, Ipopt(hessian="exact"), acceleration_limit=150.0)


def implicit_bounded_accelerations():
    """The node-only formulation with the same acceleration bound."""
    return _run(Formulation.IMPLICIT, Ipopt(hessian="exact"), acceleration_limit=150.0)


def implicit_bounded_accelerations_fatrop():
    """The same problem with fatrop on the stage-ordered NLP (CasADi's generic SX
    derivatives, since its fatrop interface takes no user Hessian), at most 300 iterations."""
    return _run(
        Formulation.IMPLICIT, Fatrop(max_iterations=300, expand=True), acceleration_limit=150.0
    )


def implicit_ipopt_lbfgs():
    return _run(Formulation.IMPLICIT, Ipopt(hessian="limited-memory"))


def implicit_ipopt_exact_200_intervals():
    """The implicit formulation at the baseline's integration step: 50 intervals x 4 RK4
    substeps = 200 implicit intervals of 7.5 ms."""
    global INTERVALS
    INTERVALS = 200
    return _run(Formulation.IMPLICIT, Ipopt(hessian="exact"))


def implicit_ipopt_generic_hessian():
    """CasADi's own MX Hessian and Jacobian instead of the node-structured ones."""
    return _run(Formulation.IMPLICIT, Ipopt(hessian="exact", structured_hessian=False))


def implicit_ipopt_gauss_newton():
    return _run(Formulation.IMPLICIT, Ipopt(hessian="gauss-newton"), least_squares=True)


def implicit_sqp_gauss_newton():
    return _run(Formulation.IMPLICIT, Sqp(hessian="gauss-newton"), least_squares=True)


CASES = [
    "naive_baseline",
    "explicit_lbfgs",
    "implicit_ipopt_exact",
    "implicit_ipopt_exact_200_intervals",
    "implicit_simpson_ipopt_exact",
    "implicit_simpson_bounded_accelerations",
    "implicit_bounded_accelerations",
    "implicit_bounded_accelerations_fatrop",
    "implicit_ipopt_lbfgs",
    "implicit_ipopt_generic_hessian",
    "implicit_ipopt_gauss_newton",
    "implicit_sqp_gauss_newton",
]

if __name__ == "__main__":
    chosen = sys.argv[1:] or CASES
    rows = run_cases(
        "sts_single_phase",
        chosen,
        timeout_s=600,
        timeouts={"implicit_sqp_gauss_newton": 120, "explicit_lbfgs": 200},
    )
    report("sts_single_phase", rows)
