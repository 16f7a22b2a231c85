"""Benchmark: what condensing the joint torques would do to the KKT solves of the stride.

The implicit transcription carries the actuated joint torques as variables, tied to the rest
by the actuated rows of the inverse dynamics, ``ID_act(q, qdot, qddot, lambda) - tau = 0``.
Condensing eliminates each torque with its row (``tau = ID_act(...)``): the KKT matrix loses
two rows and columns per torque, and the objective's torque terms bring the inverse dynamics'
Jacobian into the Hessian (a dense block per node). Whether that factorises faster is measured
here without rewriting the transcription: the Plug-in-Gait stride (47.5 kg, its own IK,
default settings) is solved, the KKT matrix is formed at its solution (the Lagrangian Hessian,
IPOPT's bound diagonal ``z / slack`` capped at 100, ``1e-3 I``) and reduced exactly by the
Schur complement of the torques and their rows. Each Hessian block then gets its rows'
absolute sums added to its diagonal (positive definite by Gershgorin, the pattern unchanged),
so that IPOPT factorises each matrix once an iteration, with no inertia correction, and the
matrices compare by their pattern alone. Each is factorised by IPOPT with MUMPS, as in a
solve, for ten iterations of the equality-constrained QP it is the KKT matrix of:

* ``full``: the transcription's KKT matrix;
* ``torques_condensed``: its Schur complement (the KKT matrix of the condensed problem);
* ``torques_removed``: the full matrix with the torques and their rows deleted and nothing
  added, the smallest pattern condensing could give (a bound, not a problem).

``pd_cpu_s`` is IPOPT's CPU time in the primal-dual system solves over the ten iterations
(one factorisation and its back-solves each), ``largest_log_regularisation`` the largest
``lg(rg)`` of its log (none: no inertia correction was needed).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/kkt_condensing.py [case ...]
"""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import inv

from harness import report, run_cases

COLUMNS = [
    "case",
    "status",
    "iterations",
    "kkt_dimension",
    "kkt_lower_nnz",
    "pd_cpu_s",
    "pd_ms_per_iteration",
    "largest_log_regularisation",
    "stride_iterations",
]

#: Cap of IPOPT's bound diagonal z / slack at the solution, and the Hessian shift.
BOUND_DIAGONAL_CAP, SHIFT = 1e2, 1e-3
QP_ITERATIONS = 10


def _scipy(matrix) -> sp.csc_matrix:
    matrix = ca.DM(matrix)
    rows, cols = matrix.sparsity().get_triplet()
    return sp.csc_matrix((np.array(matrix.nonzeros()), (rows, cols)), shape=matrix.shape)


def _casadi(matrix) -> ca.DM:
    matrix = sp.coo_matrix(matrix)
    pattern = ca.Sparsity.triplet(
        matrix.shape[0], matrix.shape[1], matrix.row.tolist(), matrix.col.tolist()
    )
    return ca.DM(pattern, matrix.data)


def _stride_kkt() -> dict:
    """The stride's Hessian block, constraint Jacobian and torque columns at its solution."""
    from stride_scaling import _pig_study

    from humoc.ocp.hessian import constraint_jacobian, lagrangian_hessian
    from humoc.studies.gait_reconstruction.settings import DEFAULT_SOLVER

    study = _pig_study(47.5, 1.505, "female")
    transcription = study.problem.transcribe(study.settings.formulation)
    solution = transcription.solve(DEFAULT_SOLVER)
    x, nlp = solution.x, transcription.nlp
    lam_g, lam_x = solution.multipliers["lam_g"], solution.multipliers["lam_x"]
    hessian = _scipy(lagrangian_hessian(transcription, upper_triangle=False)(x, [], 1.0, lam_g))
    jacobian = _scipy(constraint_jacobian(transcription)(x, [])[1])
    slack = np.minimum(x - nlp["lbx"], nlp["ubx"] - x)
    bounded = np.isfinite(slack)
    diagonal = np.zeros_like(x)
    diagonal[bounded] = np.abs(lam_x[bounded]) / np.maximum(slack[bounded], 1e-9)
    diagonal = np.minimum(diagonal, BOUND_DIAGONAL_CAP) + SHIFT
    torques, offset = [], 0
    for block in transcription.blocks:
        size = block.symbol.numel()
        if block.name.endswith("/tau"):
            torques.extend(range(offset, offset + size))
        offset += size
    torques = np.array(torques)
    by_column = jacobian.tocsc()
    rows = np.array([by_column.indices[by_column.indptr[c]] for c in torques])
    if any(by_column.indptr[c + 1] - by_column.indptr[c] != 1 for c in torques):
        raise RuntimeError("a torque enters more than its inverse-dynamics row")
    return {
        "hessian": (hessian + sp.diags(diagonal)).tocsc(),
        "jacobian": jacobian.tocsr(),
        "torques": torques,
        "torque_rows": rows,
        "stride_iterations": solution.iterations,
    }


def _factorise(hessian, jacobian) -> dict:
    """Ten IPOPT iterations on min 1/2 x'Hx + sum(x) s.t. J x = 1, |x| <= 10: each one
    factorises the KKT matrix [H J'; J 0] (plus IPOPT's own diagonals) with MUMPS."""
    n, m = hessian.shape[0], jacobian.shape[0]
    # each row's absolute sum added to its diagonal (Gershgorin): positive definite, the same
    # pattern, so that every iteration factorises once, without inertia corrections
    hessian = (hessian + sp.diags(np.asarray(abs(hessian).sum(axis=1)).ravel())).tocsc()
    x = ca.MX.sym("x", n)
    objective = 0.5 * ca.dot(x, ca.mtimes(_casadi(hessian), x)) + ca.sum1(x)
    constraints = ca.mtimes(_casadi(jacobian), x)
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "ipopt.txt"
        options = {
            "hessian_constant": "yes",
            "jac_c_constant": "yes",
            "max_iter": QP_ITERATIONS,
            "print_timing_statistics": "yes",
            "output_file": str(log),
            "file_print_level": 5,
            "print_level": 0,
        }
        solver = ca.nlpsol(
            "qp", "ipopt", {"x": x, "f": objective, "g": constraints}, {"ipopt": options}
        )
        solver(x0=0, lbg=1, ubg=1, lbx=-10, ubx=10)
        text = log.read_text()
    total = re.search(r"PDSystemSolverTotal\.*:\s*([\d.]+)", text)
    shifts = [
        float(found)
        for found in re.findall(r"^\s*\d+r?\s+\S+\s+\S+\s+\S+\s+\S+\s+\S+\s+(\S+)", text, re.M)
        if found != "-"
    ]
    iterations = solver.stats()["iter_count"]
    kkt = sp.bmat([[hessian, jacobian.T], [jacobian, None]])
    return {
        "status": solver.stats()["return_status"],
        "iterations": iterations,
        "kkt_dimension": n + m,
        "kkt_lower_nnz": sp.tril(kkt).nnz,
        "pd_cpu_s": float(total.group(1)),
        "pd_ms_per_iteration": 1e3 * float(total.group(1)) / max(iterations, 1),
        "largest_log_regularisation": max(shifts) if shifts else None,
    }


def full():
    kkt = _stride_kkt()
    return {
        **_factorise(kkt["hessian"], kkt["jacobian"]),
        "stride_iterations": kkt["stride_iterations"],
    }


def torques_removed():
    kkt = _stride_kkt()
    n, m = kkt["hessian"].shape[0], kkt["jacobian"].shape[0]
    keep = np.setdiff1d(np.arange(n), kkt["torques"])
    keep_rows = np.setdiff1d(np.arange(m), kkt["torque_rows"])
    outcome = _factorise(kkt["hessian"][keep][:, keep], kkt["jacobian"][keep_rows][:, keep])
    return {**outcome, "stride_iterations": kkt["stride_iterations"]}


def torques_condensed():
    """The Schur complement of each torque and its row: H_yy + a / s^2 J_y' J_y with a the
    torque's curvature and s its coefficient in the row (the condensed problem's Hessian)."""
    kkt = _stride_kkt()
    hessian, jacobian = kkt["hessian"], kkt["jacobian"]
    n, m = hessian.shape[0], jacobian.shape[0]
    matrix = sp.bmat([[hessian, jacobian.T], [jacobian, None]]).tocsc()
    eliminated = np.concatenate([kkt["torques"], n + kkt["torque_rows"]])
    rest = np.setdiff1d(np.arange(n + m), eliminated)
    pivot = matrix[eliminated][:, eliminated].tocsc()
    schur = (
        matrix[rest][:, rest]
        - matrix[rest][:, eliminated] @ inv(pivot) @ matrix[eliminated][:, rest]
    )
    schur = sp.csc_matrix(schur)
    schur.eliminate_zeros()
    kept = n - len(kkt["torques"])
    outcome = _factorise(schur[:kept, :kept], schur[kept:, :kept])
    return {**outcome, "stride_iterations": kkt["stride_iterations"]}


CASES = ["full", "torques_removed", "torques_condensed"]

if __name__ == "__main__":
    rows = run_cases("kkt_condensing", sys.argv[1:] or CASES, timeout_s=900)
    report("kkt_condensing", rows, COLUMNS)
