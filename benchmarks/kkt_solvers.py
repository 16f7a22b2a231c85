"""Benchmark: IPOPT's linear solvers and MUMPS settings on the stride of ``stride_three_phase``.

The same problem and solver as ``stride_three_phase.implicit_ipopt_exact`` (node-structured
exact Hessian, MUMPS), with only the KKT solve changed: MUMPS orderings, scalings and pivot
tolerance, and SPRAL (built into CasADi's IPOPT). The HSL solvers (MA27, MA57, MA86, MA97) and
Pardiso are loaded at run time from user-provided libraries that no package registry carries
freely, so they are not here. IPOPT's own timing statistics give its CPU and wall time in the
primal-dual (KKT) system solves (``kkt_cpu_s``: factorisations, back-solves, iterative
refinement), in the function evaluations and overall; on a shared machine the CPU times are
the ones to compare.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/kkt_solvers.py [case ...]
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

from stride_three_phase import build

from humoc.ocp import Ipopt

from harness import report, run_cases

COLUMNS = [
    "case",
    "status",
    "iterations",
    "wall_s",
    "solve_s",
    "ipopt_cpu_s",
    "kkt_cpu_s",
    "evaluations_cpu_s",
]


def _run(**options) -> dict:
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "ipopt.txt"
        options = {
            "print_timing_statistics": "yes",
            "output_file": str(log),
            "file_print_level": 3,
            **options,
        }
        solution = build().solve(Ipopt(hessian="exact", options=options))
        text = log.read_text()
    timings = {}
    for key, name in (
        ("kkt", "PDSystemSolverTotal"),
        ("ipopt", "OverallAlgorithm"),
        ("evaluations", "Function Evaluations"),
    ):
        found = re.search(
            rf"^\s*{name}\.*:\s*([\d.]+) \(sys:\s*[\d.]+ wall:\s*([\d.]+)\)", text, re.MULTILINE
        )
        if found:
            timings[f"{key}_cpu_s"] = float(found.group(1))
            timings[f"{key}_wall_s"] = float(found.group(2))
    return {
        "status": solution.status,
        "iterations": solution.iterations,
        "objective": solution.objective,
        "solve_s": solution.timings_s["solve"],
        **timings,
    }


def mumps_default():
    """IPOPT's defaults for MUMPS (automatic ordering and scaling, pivot tolerance 1e-6)."""
    return _run()


def mumps_default_again():
    """The baseline once more at the end of the run (the machine's load drifts)."""
    return _run()


def mumps_amd():
    return _run(mumps_pivot_order=0)


def mumps_amf():
    return _run(mumps_pivot_order=2)


def mumps_pord():
    return _run(mumps_pivot_order=4)


def mumps_metis():
    return _run(mumps_pivot_order=5)


def mumps_qamd():
    return _run(mumps_pivot_order=6)


def mumps_no_scaling():
    return _run(mumps_scaling=0, mumps_permuting_scaling=0)


def mumps_pivtol_1e_8():
    return _run(mumps_pivtol=1e-8)


def spral_default():
    """SPRAL's defaults (METIS ordering, MC64 scaling), on the CPU."""
    os.environ.setdefault("OMP_CANCELLATION", "TRUE")
    os.environ.setdefault("OMP_PROC_BIND", "TRUE")
    return _run(linear_solver="spral")


def spral_matching():
    """SPRAL with matching-based ordering and scaling (for indefinite systems)."""
    os.environ.setdefault("OMP_CANCELLATION", "TRUE")
    os.environ.setdefault("OMP_PROC_BIND", "TRUE")
    return _run(linear_solver="spral", spral_order="matching", spral_scaling="matching")


CASES = [
    "mumps_default",
    "mumps_amd",
    "mumps_amf",
    "mumps_pord",
    "mumps_metis",
    "mumps_qamd",
    "mumps_no_scaling",
    "mumps_pivtol_1e_8",
    "spral_default",
    "spral_matching",
    "mumps_default_again",
]

if __name__ == "__main__":
    chosen = sys.argv[1:] or CASES
    rows = run_cases("kkt_solvers", chosen, timeout_s=300)
    report("kkt_solvers", rows, COLUMNS)
