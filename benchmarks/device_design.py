"""Benchmark: the 17-stage device design problems of thesis §7.1-7.4 (six scenarios).

Each case stacks the six percentile subjects' requirements (Fig. 7.2) and solves with one
shared design: ``nurse`` from the initial design, ``nurse_initial`` with the initial design
fixed (the effort it needs on the same trajectories), ``nurse_reversed`` with the scenarios in
reverse order (the same design expected); likewise ``rollator`` (from Table 7.3's prototype
with Joint 1 and the segments restored to reach every handle position), ``rollator_initial``
(that restored prototype fixed, without the actuator and tipping constraints, which it
violates) and ``rollator_reversed``. Target: under 60 s a problem.

The requirements come from a folder (``HUMOC_REQUIREMENTS``, default
/tmp/humoc-bench-requirements/<level>); a missing folder is filled first by solving the six
sit-to-stand problems (not timed).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/device_design.py [case ...]
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from humoc.anthropometry import PERCENTILE_SUBJECTS, preset
from humoc.model import build_sts_model
from humoc.studies import sit_to_stand_files as files
from humoc.studies.device_design import DEVICES, scenario_from_requirements
from humoc.studies.sit_to_stand import SitToStandSettings, solve_series

from harness import SOLVE_COLUMNS, report, run_cases

ROOT = Path(os.environ.get("HUMOC_REQUIREMENTS", "/tmp/humoc-bench-requirements"))


def requirements_folder(level: str) -> Path:
    folder = ROOT / level
    if len(list(folder.glob("*.json"))) < len(PERCENTILE_SUBJECTS):
        folder.mkdir(parents=True, exist_ok=True)
        models = [build_sts_model(preset(name)) for name in PERCENTILE_SUBJECTS]
        results = solve_series(models, level, SitToStandSettings())
        for name, result in zip(PERCENTILE_SUBJECTS, results, strict=True):
            files.write_requirements(result, folder / f"{name}.json")
    return folder


def _scenarios(level: str):
    folder = requirements_folder(level)
    return [
        scenario_from_requirements(files.read_requirements(path), path.stem, str(path))
        for path in sorted(folder.glob("*.json"))
    ]


def _case(device: str, fixed: bool, reverse: bool = False) -> dict:
    design_class = DEVICES[device]
    scenarios = _scenarios(design_class.level)
    if reverse:
        scenarios = scenarios[::-1]
    design = design_class.fixed_initial(scenarios) if fixed else design_class(scenarios)
    result = design.solve()
    s = result.solution
    extra = {}
    if device == "rollator":
        extra = {"design_effort": result.design_effort, "checks": result.rollator_checks()}
    return extra | {
        "status": s.status,
        "iterations": s.iterations,
        "solve_s": result.wall_s,
        "objective": s.objective,
        "max_constraint_violation": s.max_constraint_violation,
        "max_tracking_error_m": result.max_tracking_error_m,
        "squared_torque": result.squared_torque_integral,
        "stages": 3 * len(result.design.scenarios) - 1,
        "parameters": result.parameters_dict(),
    }


def nurse() -> dict:
    return _case("nurse", False)


def nurse_initial() -> dict:
    return _case("nurse", True)


def nurse_reversed() -> dict:
    """The six scenarios listed in reverse order: the design must not change."""
    return _case("nurse", False, reverse=True)


def rollator() -> dict:
    return _case("rollator", False)


def rollator_initial() -> dict:
    return _case("rollator", True)


def rollator_reversed() -> dict:
    return _case("rollator", False, reverse=True)


CASES = [
    "nurse",
    "nurse_initial",
    "nurse_reversed",
    "rollator",
    "rollator_initial",
    "rollator_reversed",
]


def check_rollator(rows: list[dict]) -> list[str]:
    """The acceptance checks on the rollator cases that ran: a line per check, FAIL on a miss."""
    cases = {row["case"]: row for row in rows if "checks" in row}
    lines = []

    def check(name, ok, value):
        lines.append(f"{'PASS' if ok else 'FAIL'} {name}: {value}")

    for case, row in cases.items():
        if case == "rollator_initial":
            continue
        c = row["checks"]
        check(
            f"{case} tracking < 1e-8 m",
            row["max_tracking_error_m"] < 1e-8,
            row["max_tracking_error_m"],
        )
        force = max(c["max_actuator_force_per_side_n"])
        check(f"{case} force <= 550 N", force <= 550 * (1 + 1e-6), force)
        check(
            f"{case} length bounds",
            min(c["min_length_margin_m"]) >= -1e-7,
            c["min_length_margin_m"],
        )
        check(f"{case} no tipping", min(c["min_wheel_load_n"]) >= 0, c["min_wheel_load_n"])
        check(f"{case} wall < 60 s", row["wall_s"] < 60, row["wall_s"])
    if {"rollator", "rollator_reversed"} <= set(cases):
        a, b = (cases[k]["parameters"] for k in ("rollator", "rollator_reversed"))
        diff = max(abs(a[k] - b[k]) for k in a)
        check("order invariance < 1e-6 m", diff < 1e-6, diff)
    if {"rollator", "rollator_initial"} <= set(cases):
        o, i = cases["rollator"], cases["rollator_initial"]
        effort = o["design_effort"] / i["design_effort"]
        torque = o["squared_torque"] / i["squared_torque"]
        check("effort (7.5a) optimised / restored prototype < 1", effort < 1, effort)
        check("squared torque optimised / restored prototype < 1", torque < 1, torque)
    return lines


if __name__ == "__main__":
    chosen = sys.argv[1:] or [c for c in CASES if c.split("_")[0] in DEVICES]
    for case in chosen:  # requirements first, outside the timed cases
        requirements_folder(DEVICES[case.split("_")[0]].level)
    rows = run_cases("device_design", chosen)
    report("device_design", rows, [*SOLVE_COLUMNS, "max_tracking_error_m", "stages"])
    for line in check_rollator(rows):
        print(line)
