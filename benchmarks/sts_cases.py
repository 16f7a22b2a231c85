"""Benchmark: the sit-to-stand cases of thesis Chapter 6 as ``humoc sts`` solves them.

Each mobility level for the 50th-percentile elderly male (Table 6.2), and the assisted set of
the six percentile subjects (Table 6.4) solved one after the other, each started from its
neighbour's solution. Beside them, in the same run: the same grid without the acceleration
bound (the baseline the study replaced, whose solution re-simulation shows to be exploited:
see its interval errors), and the fourth-order ``IMPLICIT_SIMPSON`` formulation as a check of
the default. ``wall_s`` includes the re-simulation of every interval (about 0.5 s).
Targets: under 3 s per case, under 20 s for the six subjects.

    .venv/bin/python benchmarks/sts_cases.py [case ...]
"""

from __future__ import annotations

import dataclasses
import sys

from humoc.anthropometry import PERCENTILE_SUBJECTS, preset
from humoc.model import build_sts_model
from humoc.ocp import Formulation
from humoc.studies.sit_to_stand import SitToStand, SitToStandSettings, solve_series

from harness import SOLVE_COLUMNS, report, run_cases

COLUMNS = [*SOLVE_COLUMNS, "duration_s", "max_interval_error_rad"]


def _row(result) -> dict:
    s = result.solution
    errors = result.interval_errors()
    return {
        "status": s.status,
        "iterations": s.iterations,
        "objective": s.objective,
        "max_constraint_violation": s.max_constraint_violation,
        "solve_s": s.timings_s["solve"],
        "duration_s": sum(result.phase_durations_s.values()),
        "max_interval_error_rad": float(max(e.max() for e in errors.values())),
    }


def _level(level: str, settings: SitToStandSettings | None = None) -> dict:
    model = build_sts_model(preset("elderly-male-p50"))
    return _row(SitToStand(model, level, settings=settings).solve())


def high_dynamic():
    return _level("high-dynamic")


def unimpaired():
    return _level("unimpaired")


def severely_impaired():
    return _level("severely-impaired")


def unimpaired_unbounded_baseline():
    """The default without the acceleration bound."""
    settings = dataclasses.replace(SitToStandSettings(), acceleration_limit_rad_s2=1e6)
    return _level("unimpaired", settings)


def unimpaired_simpson():
    """Dynamics also at the interval midpoints (fourth order)."""
    settings = dataclasses.replace(SitToStandSettings(), formulation=Formulation.IMPLICIT_SIMPSON)
    return _level("unimpaired", settings)


def six_percentiles_assisted():
    models = [build_sts_model(preset(name)) for name in PERCENTILE_SUBJECTS]
    results = solve_series(models, "severely-impaired")
    rows = [_row(r) for r in results]
    return {
        "status": ", ".join(sorted({r["status"] for r in rows})),  # the solver's, each subject
        "iterations": sum(r["iterations"] for r in rows),
        "objective": sum(r["objective"] for r in rows),
        "max_constraint_violation": max(r["max_constraint_violation"] for r in rows),
        "solve_s": sum(r["solve_s"] for r in rows),
        "duration_s": sum(r["duration_s"] for r in rows),
        "max_interval_error_rad": max(r["max_interval_error_rad"] for r in rows),
    }


CASES = [
    "high_dynamic",
    "unimpaired",
    "severely_impaired",
    "unimpaired_unbounded_baseline",
    "unimpaired_simpson",
    "six_percentiles_assisted",
]

if __name__ == "__main__":
    chosen = sys.argv[1:] or CASES
    rows = run_cases("sts_cases", chosen, timeout_s=600)
    report("sts_cases", rows, COLUMNS)
