"""Benchmark: a three-stage stepping problem of the 34-DoF gait model (thesis §5.2.2 style).

The average young adult male (Table A.1) stands on his right foot, flat on the ground with
the non-redundant contact set of the thesis (heel x y z, hallux y z, Meta5 z), and lowers his
lifted left foot (flat-foot single stance, 20 intervals, 0.4 s); the left heel strikes the
ground (impact, e = 0, a zero-duration stage); double stance follows (10 intervals, 0.2 s) on
the right foot and the left heel. The joint angles track a given trajectory in the least-squares
sense with a small torque regularisation; torques are bounded by 200 N m. The initial guess is
the reference interpolated, with velocities, contact forces and torques derived from it.

    .venv/bin/python benchmarks/stride_three_phase.py [case ...]
"""

from __future__ import annotations

import os
import shutil
import sys

import casadi as ca
import numpy as np

from humoc.anthropometry import preset
from humoc.dynamics import ModelFunctions
from humoc.model import build_gait_model
from humoc.ocp import (
    Contact,
    Fatrop,
    Impact,
    Ipopt,
    LeastSquares,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    Sqp,
    guess,
)
from humoc.ocp.codegen import cache_folder

from harness import report, run_cases

SINGLE_INTERVALS, DOUBLE_INTERVALS = 20, 10
SINGLE_S, DOUBLE_S = 0.4, 0.2


#: A cache of its own, so that the first codegen case starts empty.
CODEGEN_CACHE = cache_folder() / "stride_three_phase"


def standing_pose(model: ModelFunctions, lift: float) -> np.ndarray:
    """Upright on a flat right foot; the left leg flexed by ``lift`` rad at the knee."""
    names = model.dof_names
    q = np.array([np.clip(0.0, *d.position_bounds) for d in model.tree.dofs])

    def set_(name, value):
        q[names.index(name)] = value

    for side in ("right", "left"):
        knee = 0.03 + (lift if side == "left" else 0.0)
        set_(f"knee_{side}_rotY", knee)
        set_(f"hip_{side}_rotY", -knee / 2 - (lift / 2 if side == "left" else 0.0))
        set_(f"ankle_{side}_rotY", -(q[names.index(f"hip_{side}_rotY")] + knee))
    set_("pelvis_transZ", 0.0)
    heel = model.point_position(q, "heel_right")
    set_("pelvis_transZ", -heel[2])
    return q


def build() -> OptimalControlProblem:
    model = ModelFunctions(build_gait_model(preset("adult-male-average"), torque_limit_nm=200.0))
    lifted, down = standing_pose(model, 0.5), standing_pose(model, 0.0)
    right = (
        Contact("heel_right", "xyz"),
        Contact("hallux_right", "yz"),
        Contact("meta5_right", "z"),
    )
    problem = OptimalControlProblem()
    problem.add_phase(
        Phase("single", model, intervals=SINGLE_INTERVALS, duration=SINGLE_S, contacts=right)
    )
    problem.add_phase(
        Phase(
            "double",
            model,
            intervals=DOUBLE_INTERVALS,
            duration=DOUBLE_S,
            contacts=(*right, Contact("heel_left", "xyz")),
        ),
        transition=Impact(0.0),
    )

    def reference(n):  # lifted -> down over the single stance, then held
        s = ca.fmin(n.t / SINGLE_S, 1.0)
        return ca.DM(lifted) + s * ca.DM(down - lifted)

    rotational = [i for i, d in enumerate(model.tree.dofs) if d.kind == "rotation"]
    for phase in ("single", "double"):
        problem.add_objective(
            f"track_{phase}", LeastSquares(lambda n: (n.q - reference(n))[rotational], phase)
        )
        problem.add_objective(f"torque_{phase}", LeastSquares(lambda n: 1e-2 * n.tau, phase))
    problem.add_constraint(
        "right_foot_flat",
        NodeConstraint(
            lambda n: ca.vertcat(
                *[n.point_position(f"{p}_right")[2] for p in ("heel", "hallux", "meta5")]
            ),
            "single",
            "start",
        ),
    )
    problem.add_constraint("at_rest", NodeConstraint(lambda n: n.qdot, "single", "start"))
    problem.add_constraint(
        "left_heel_strike",
        NodeConstraint(lambda n: n.point_position("heel_left")[2], "single", "end"),
    )
    problem.set_initial_guess("single", "q", guess.linear(lifted, down))
    problem.set_initial_guess("double", "q", guess.constant(down))
    # velocities by differences, contact forces and torques by inverse dynamics
    problem.derive_initial_guess("single")
    problem.derive_initial_guess("double")
    return problem


def _run(solver, parallel_threads: int = 1, codegen: bool = False) -> dict:
    solution = build().solve(solver, parallel_threads=parallel_threads, codegen=codegen)
    return {
        "status": solution.status,
        "iterations": solution.iterations,
        "objective": solution.objective,
        "max_constraint_violation": solution.max_constraint_violation,
        "solve_s": solution.timings_s["solve"],
    }


def implicit_ipopt_exact():
    return _run(Ipopt(hessian="exact"))


def implicit_ipopt_exact_2_threads():
    return _run(Ipopt(hessian="exact"), parallel_threads=2)


def implicit_ipopt_exact_codegen_first():
    """Node Hessians and Jacobians compiled to C, into an empty cache (compile time in
    setup)."""
    shutil.rmtree(CODEGEN_CACHE, ignore_errors=True)
    return implicit_ipopt_exact_codegen_cached()


def implicit_ipopt_exact_codegen_cached():
    """The same with the libraries the previous case left in the cache."""
    os.environ["HUMOC_CACHE"] = str(CODEGEN_CACHE)
    return _run(Ipopt(hessian="exact"), codegen=True)


def implicit_ipopt_exact_codegen_cached_2_threads():
    """Cached compiled node derivatives, evaluated in two threads."""
    os.environ["HUMOC_CACHE"] = str(CODEGEN_CACHE)
    return _run(Ipopt(hessian="exact"), parallel_threads=2, codegen=True)


def implicit_fatrop():
    """fatrop on the stage-ordered NLP, CasADi's generic derivatives, at most 300 iterations."""
    return _run(Fatrop(max_iterations=300))


def _sqp_gauss_newton(qp_solver: str, qp_options: dict | None = None):
    """CasADi's sqpmethod with the Gauss-Newton Hessian of the least-squares objective and
    the node-structured constraint Jacobian; at most 100 SQP iterations."""
    options = {"qpsol_options": qp_options} if qp_options else {}
    return _run(
        Sqp(hessian="gauss-newton", qp_solver=qp_solver, max_iterations=100, options=options)
    )


QUIET = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}


def sqp_gauss_newton_qrqp():
    return _sqp_gauss_newton("qrqp")


def sqp_gauss_newton_ipqp():
    """CasADi's sparse interior-point QP solver with MUMPS for each Gauss-Newton QP."""
    return _sqp_gauss_newton("ipqp", {**QUIET, "linear_solver": "mumps"})


def sqp_gauss_newton_osqp():
    return _sqp_gauss_newton("osqp", {"error_on_fail": False, "osqp": {"verbose": False}})


def sqp_gauss_newton_osqp_tight():
    """OSQP with tight tolerances and solution polishing for each QP."""
    settings = {"verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9, "polish": True}
    return _sqp_gauss_newton(
        "osqp", {"error_on_fail": False, "osqp": {**settings, "max_iter": 20000}}
    )


def sqp_gauss_newton_qpoases():
    return _sqp_gauss_newton("qpoases", {"error_on_fail": False, "printLevel": "none"})


def sqp_gauss_newton_hpipm():
    return _sqp_gauss_newton("hpipm", {"error_on_fail": False})


def sqp_gauss_newton_ipopt_qp():
    """Each Gauss-Newton QP solved by IPOPT with MUMPS (``qp_solver="ipopt"``)."""
    return _run(Sqp(hessian="gauss-newton", qp_solver="ipopt", max_iterations=100))


def sqp_gauss_newton_ipopt_qp_soc():
    """The same with second-order corrections and up to 10 line-search trials."""
    options = {"second_order_corrections": True, "max_iter_ls": 10}
    return _run(Sqp(hessian="gauss-newton", qp_solver="ipopt", max_iterations=100, options=options))


def implicit_ipopt_exact_monotone():
    return _run(Ipopt(hessian="exact", options={"mu_strategy": "monotone"}))


def implicit_ipopt_lbfgs():
    return _run(Ipopt(hessian="limited-memory"))


def implicit_ipopt_generic_hessian():
    """CasADi's own MX Hessian and Jacobian instead of the node-structured ones."""
    return _run(Ipopt(hessian="exact", structured_hessian=False))


def implicit_ipopt_gauss_newton():
    return _run(Ipopt(hessian="gauss-newton"))


CASES = [
    "implicit_ipopt_exact_codegen_first",
    "implicit_ipopt_exact_codegen_cached",
    "implicit_ipopt_exact_codegen_cached_2_threads",
    "implicit_ipopt_exact",
    "implicit_ipopt_exact_2_threads",
    "implicit_ipopt_exact_monotone",
    "implicit_fatrop",
    "sqp_gauss_newton_qrqp",
    "sqp_gauss_newton_ipqp",
    "sqp_gauss_newton_osqp",
    "sqp_gauss_newton_osqp_tight",
    "sqp_gauss_newton_qpoases",
    "sqp_gauss_newton_hpipm",
    "sqp_gauss_newton_ipopt_qp",
    "sqp_gauss_newton_ipopt_qp_soc",
    "implicit_ipopt_lbfgs",
    "implicit_ipopt_gauss_newton",
    "implicit_ipopt_generic_hessian",
]

if __name__ == "__main__":
    chosen = sys.argv[1:] or CASES
    rows = run_cases(
        "stride_three_phase",
        chosen,
        timeout_s=300,
        timeouts={
            "implicit_ipopt_exact_codegen_first": 1800,
            **{case: 200 for case in CASES if case.startswith("sqp_")},
            "sqp_gauss_newton_ipopt_qp": 300,
            "sqp_gauss_newton_ipopt_qp_soc": 400,
        },
    )
    report("stride_three_phase", rows)
