"""Benchmark: one, two and three strides solved jointly, and warm starts of the
reconstruction, measured on counts as well as seconds.

Two walks, each with the inverse kinematics of ``humoc reconstruct`` (scaled from its static
trial, robust IK, the joints no marker sees made rigid), default reconstruction settings:

* the multi-stride walk (``gait_multistride/c3dparser_RCH.08.c3d``, 48.8 kg, female; two
  complete strides, from its stride with the most plate events, 6.543 s): one and two strides;
* the functional walk (``gait_multistride/btk_FunctionalWalk.c3d``, 60 kg, 1.68 m; the file
  stores no sex, female assumed; three complete strides from the right toe off at 4.110 s, 9
  of their 15 events on the plates): one, two and three strides.

Each case reports, beside the wall and solve times, what grows with the problem: nodes,
variables, constraints, nonzeros of the constraint Jacobian and of the Lagrangian Hessian
(IPOPT's count, the KKT matrix is their sum plus the variables' diagonal), iterations,
evaluations of the objective, constraints and Hessian, and IPOPT's CPU time in the KKT solves
(``kkt_cpu_s``: MUMPS's factorisations and back-solves) and in the function evaluations. The
IK is run in each case and not timed. The run ends with the ratios to one stride of the same
walk (the target: two strides at most 2.2 times one stride's wall time, three 3.3 times).

The warm-start cases solve the Plug-in-Gait stride of a second subject (61.3 kg, 1.62 m, male)
cold and from the first subject's solution (same trial, same grid).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/stride_scaling.py [case ...]
"""

from __future__ import annotations

import dataclasses
import re
import sys
import tempfile
import time
from pathlib import Path

from harness import report, run_cases

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
RCH = DATA / "gait_multistride" / "c3dparser_RCH.08.c3d"
RCH_STATIC = DATA / "gait_multistride" / "c3dparser_RCH.01_static.c3d"
WALK3 = DATA / "gait_multistride" / "btk_FunctionalWalk.c3d"
WALK3_STATIC = DATA / "gait_multistride" / "btk_FunctionalStatic.c3d"
#: The right toe off that begins the functional walk's three complete strides [s].
WALK3_START_S = 4.110
PIG = DATA / "gait_fullbody" / "btk_PiG_Motion-FlatFoot-Full.c3d"
PIG_STATIC = DATA / "gait_fullbody" / "btk_PiG_Calibration-FlatFoot-Full.c3d"

COLUMNS = [
    "case",
    "status",
    "nodes",
    "iterations",
    "wall_s",
    "solve_s",
    "variables",
    "constraints",
    "jacobian_nnz",
    "hessian_nnz",
    "objective_evaluations",
    "hessian_evaluations",
    "kkt_cpu_s",
    "evaluations_cpu_s",
    "ipopt_cpu_s",
    "objective",
    "joint_rms_deg",
    "peak_rss_mb",
]

_COUNTS = {
    "variables": r"Total number of variables\.*:\s*(\d+)",
    "equality_constraints": r"Total number of equality constraints\.*:\s*(\d+)",
    "inequality_constraints": r"Total number of inequality constraints\.*:\s*(\d+)",
    "jacobian_equality_nnz": r"Number of nonzeros in equality constraint Jacobian\.*:\s*(\d+)",
    "jacobian_inequality_nnz": r"Number of nonzeros in inequality constraint Jacobian\.*:\s*(\d+)",
    "hessian_nnz": r"Number of nonzeros in Lagrangian Hessian\.*:\s*(\d+)",
    "objective_evaluations": r"Number of objective function evaluations\s*=\s*(\d+)",
    "constraint_evaluations": r"Number of equality constraint evaluations\s*=\s*(\d+)",
    "hessian_evaluations": r"Number of Lagrangian Hessian evaluations\s*=\s*(\d+)",
}


def _solver(log: Path):
    from humoc.studies.gait_reconstruction.settings import DEFAULT_SOLVER

    options = {
        **DEFAULT_SOLVER.options,
        "print_timing_statistics": "yes",
        "output_file": str(log),
        "file_print_level": 5,
    }
    return dataclasses.replace(DEFAULT_SOLVER, options=options)


def _parse(text: str) -> dict:
    found = {}
    for key, pattern in _COUNTS.items():
        match = re.search(pattern, text)
        if match:
            found[key] = int(match.group(1))
    found["constraints"] = found.get("equality_constraints", 0) + found.get(
        "inequality_constraints", 0
    )
    found["jacobian_nnz"] = found.get("jacobian_equality_nnz", 0) + found.get(
        "jacobian_inequality_nnz", 0
    )
    for key, name in (
        ("kkt", "PDSystemSolverTotal"),
        ("ipopt", "OverallAlgorithm"),
        ("evaluations", "Function Evaluations"),
    ):
        match = re.search(
            rf"^\s*{name}\.*:\s*([\d.]+) \(sys:\s*[\d.]+ wall:\s*([\d.]+)\)", text, re.M
        )
        if match:
            found[f"{key}_cpu_s"] = float(match.group(1))
    return found


def _solve(study, initial=None) -> dict:
    from humoc.studies.gait_reconstruction.result import ReconstructionResult

    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "ipopt.txt"
        started = time.perf_counter()
        transcription = study.problem.transcribe(study.settings.formulation)
        solution = transcription.solve(_solver(log), initial=initial)
        seconds = time.perf_counter() - started
        counts = _parse(log.read_text())
    result = ReconstructionResult(study, solution, seconds)
    return {
        "status": solution.status,
        "iterations": solution.iterations,
        "objective": solution.objective,
        "solve_s": solution.timings_s["solve"],
        "solve_and_setup_s": seconds,
        "joint_rms_deg": result.joint_rms_deg(),
        "solution": solution,
        **counts,
    }


def _walk(trial_path: Path, static_path: Path, strides: int, start_s=None) -> dict:
    """``strides`` strides of a walk as one problem, with the IK and events of
    ``humoc reconstruct`` (the IK read back from its folder, as the command does)."""
    from humoc.mocap import load_ik_result, load_trial
    from humoc.studies.gait_reconstruction import GaitReconstruction, ReconstructionSettings
    from humoc.workflows.ik import IKSettings, ik_folder
    from humoc.workflows.reconstruction import observed_model_and_q

    with tempfile.TemporaryDirectory() as folder:
        ik_folder(trial_path, Path(folder), IKSettings(sex="female"), static=static_path)
        ik = load_ik_result(Path(folder))
    trial = load_trial(trial_path)
    model, q, _ = observed_model_and_q(ik.model, ik.result.q, ik.result.locked_dofs)
    study = GaitReconstruction.from_trial(
        trial,
        ik,
        ReconstructionSettings(),
        start_s=start_s,
        strides=strides,
        model=model,
        ik_q=q,
    )
    outcome = _solve(study)
    outcome.pop("solution")
    outcome["nodes"] = sum(stage.intervals + 1 for stage in study.stages)
    outcome["start_s"], outcome["end_s"] = study.start_s, study.end_s
    return outcome


def rch_one_stride():
    return _walk(RCH, RCH_STATIC, 1)


def rch_two_strides():
    return _walk(RCH, RCH_STATIC, 2)


def walk3_one_stride():
    return _walk(WALK3, WALK3_STATIC, 1, WALK3_START_S)


def walk3_two_strides():
    return _walk(WALK3, WALK3_STATIC, 2, WALK3_START_S)


def walk3_three_strides():
    return _walk(WALK3, WALK3_STATIC, 3, WALK3_START_S)


def _pig_study(mass_kg, height_m, sex):
    from humoc.mocap import fill_gaps, inverse_kinematics, load_trial, low_pass, scale_model
    from humoc.studies.gait_reconstruction import GaitReconstruction, reconstruction_events

    trial = load_trial(PIG)
    model = scale_model(load_trial(PIG_STATIC), mass_kg=mass_kg, height_m=height_m, sex=sex).model
    ik = inverse_kinematics(model, low_pass(fill_gaps(trial.markers)))
    return GaitReconstruction(
        model, ik.time_s, ik.q, reconstruction_events(trial), plates=trial.force_plates
    )


def pig_second_subject_cold():
    outcome = _solve(_pig_study(61.3, 1.62, "male"))
    outcome.pop("solution")
    return outcome


def pig_second_subject_from_first():
    """The second subject started from the first subject's solution (x and multipliers)."""
    first = _solve(_pig_study(47.5, 1.505, "female"))["solution"]
    outcome = _solve(_pig_study(61.3, 1.62, "male"), initial=first)
    outcome.pop("solution")
    return outcome


def pig_second_subject_from_first_x_only():
    """As above, from the first subject's x alone (IPOPT's cold multipliers and barrier)."""
    first = _solve(_pig_study(47.5, 1.505, "female"))["solution"]
    outcome = _solve(_pig_study(61.3, 1.62, "male"), initial=first.x)
    outcome.pop("solution")
    return outcome


CASES = [
    "rch_one_stride",
    "rch_two_strides",
    "walk3_one_stride",
    "walk3_two_strides",
    "walk3_three_strides",
    "pig_second_subject_cold",
    "pig_second_subject_from_first",
    "pig_second_subject_from_first_x_only",
]

#: The cases of several strides, by walk: (case, strides), the one-stride case first.
SERIES = {
    "rch": [("rch_one_stride", 1), ("rch_two_strides", 2)],
    "walk3": [("walk3_one_stride", 1), ("walk3_two_strides", 2), ("walk3_three_strides", 3)],
}


def ratios(rows: list[dict]) -> list[str]:
    """Lines of each walk's several-stride cases against its one-stride case of this run."""
    by_case = {row["case"]: row for row in rows}
    lines = []
    for walk, series in SERIES.items():
        one = by_case.get(series[0][0])
        if one is None or one.get("iterations", -1) < 0:
            continue
        for case, strides in series[1:]:
            row = by_case.get(case)
            if row is None or row.get("iterations", -1) < 0:
                continue
            parts = [f"{walk} {strides} strides / 1:"]
            for key in ("wall_s", "solve_s", "iterations", "hessian_nnz", "kkt_cpu_s"):
                if one.get(key) and row.get(key) is not None:
                    parts.append(f"{key} {row[key] / one[key]:.2f}")
            lines.append(" ".join(parts) + f" (target {1.1 * strides:.1f} on wall_s)")
    return lines


if __name__ == "__main__":
    chosen = sys.argv[1:] or CASES
    rows = run_cases("stride_scaling", chosen, timeout_s=1800)
    report("stride_scaling", rows, COLUMNS)
    print("\n".join(ratios(rows)))
