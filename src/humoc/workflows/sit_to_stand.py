"""The sit-to-stand step: optimal sit-to-stand of the planar 8-DoF model (thesis Chapter 6).

One mobility level for one subject, all three levels side by side (``levels="all"``, Table
6.2, Figs. 6.6-6.7), or the assisted rising of the six percentile subjects of Table 6.3
(``percentiles``, Table 6.4, Fig. 6.8), whose support trajectories [m] and forces [N] are
written as requirements files for the design step. Durations are in s, torques in N m.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from humoc.anthropometry import PERCENTILE_SUBJECTS, Subject, preset
from humoc.dynamics import ModelFunctions
from humoc.figures import save_figure
from humoc.mocap import load_ik_result
from humoc.model import build_sts_model
from humoc.options import choice
from humoc.studies import sit_to_stand_files as files
from humoc.studies.sit_to_stand import (
    THESIS_TABLE_6_2,
    THESIS_TABLE_6_4,
    MobilityLevel,
    SitToStand,
    SitToStandResult,
    SitToStandSettings,
    chair_for_knee_flexion,
    chair_of_height,
    solve_series,
)
from humoc.studies.sit_to_stand_recording import (
    comparison_rows,
    recorded_rises,
    seated_knee_flexion_rad,
)
from humoc.workflows.output import Reporter, write_results

NAME = "sts"
LEVELS = [str(level) for level in MobilityLevel]
ALL_LEVELS = "all"
DEFAULT_SUBJECT = "elderly-male-p50"


@dataclass(frozen=True)
class SitToStandStepSettings:
    """Which rises to predict.

    Attributes:
        level: a :class:`MobilityLevel` or its value, or ``"all"`` (:data:`ALL_LEVELS`) for
            every level side by side.
        percentiles: the assisted rising of the six subjects of Table 6.3 instead: severely
            impaired, or moderately impaired (a handle, §7.3) with that ``level``.
        subject: who rises (default the 50th-percentile elderly male; ignored with
            ``percentiles`` or ``compare``).
        seat_height_m: seat height [m] (None: thighs horizontal with the knees above the toes).
        compare: an IK folder of a recorded sit-to-stand: predict for its subject, seated with
            the recorded knee flexion, and compare durations and joint ranges.
        problem: the optimal control problem's settings (intervals, formulation).

    Raises:
        InputError: an unknown level.
    """

    level: MobilityLevel | Literal["all"] = MobilityLevel.UNIMPAIRED
    percentiles: bool = False
    subject: Subject = field(default_factory=lambda: preset(DEFAULT_SUBJECT))
    seat_height_m: float | None = None
    compare: Path | None = None
    problem: SitToStandSettings = field(default_factory=SitToStandSettings)

    def __post_init__(self):
        level = choice(MobilityLevel, self.level, "--level", also=(ALL_LEVELS,))
        object.__setattr__(self, "level", level)


def _study(model, level, step: SitToStandStepSettings, knee_flexion=None) -> SitToStand:
    chair = None
    functions = ModelFunctions(model)
    if step.seat_height_m is not None:
        chair = chair_of_height(functions, step.seat_height_m)
    elif knee_flexion is not None:
        chair = chair_for_knee_flexion(functions, knee_flexion)
    return SitToStand(model, level, chair=chair, settings=step.problem)


def _report_case(reporter: Reporter, label: str, result: SitToStandResult) -> None:
    d = result.phase_durations_s
    state = "converged" if result.converged else f"NOT CONVERGED ({result.solution.status})"
    reporter.progress(
        f"{label}: {state} in {result.solution.iterations} iterations, {result.wall_s:.1f} s; "
        f"preparation {d['preparation']:.3f} s, transfer {d['transfer']:.3f} s"
    )


def _case_entry(result: SitToStandResult, folder: str) -> dict:
    entry = result.summary()
    errors = result.interval_errors()
    entry["max_interval_error_rad"] = float(max(e.max() for e in errors.values()))
    entry["folder"] = folder
    return entry


def sit_to_stand_folder(
    out: Path, settings: SitToStandStepSettings | None = None, reporter: Reporter | None = None
) -> dict:
    """Solve the rises of ``settings`` and write their folders, tables, figures (and
    requirements files with ``percentiles``) and ``results.json`` (last) into ``out`` (created
    when missing). Returns the results (without the header keys of ``results.json``);
    ``converged`` says whether every case converged.

    Raises:
        InputError: an unreadable ``compare`` folder, a chair the model cannot sit on.
    """
    step = settings or SitToStandStepSettings()
    reporter = reporter or Reporter(echo=False)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    if step.percentiles:
        cases = _run_percentiles(step, reporter)
        table = files.durations_rows(cases, THESIS_TABLE_6_4)
        table_path = files.write_rows(table, out / "durations.csv")
        results = [r for _, r in cases]
        save_figure(files.support_figure(results, [c for c, _ in cases]), out, "support")
    else:
        rises, knee_flexion = None, None
        if step.compare is not None:
            recording = load_ik_result(step.compare)
            rises = recorded_rises(recording.result)
            knee_flexion = seated_knee_flexion_rad(rises)
            subject = recording.model.subject
            reporter.progress(
                f"recording: {len(rises)} rises, seated knee flexion "
                f"{np.degrees(knee_flexion):.0f} deg"
            )
        else:
            subject = step.subject
        model = build_sts_model(subject)
        levels = LEVELS if step.level == ALL_LEVELS else [step.level]
        cases = []
        for level in levels:
            reporter.progress(f"solving {level} ...")
            study = _study(model, level, step, knee_flexion)
            result = study.solve(progress=reporter.solver_progress())
            _report_case(reporter, level, result)
            cases.append((level, result))
        table = files.durations_rows(cases, THESIS_TABLE_6_2 if _is_thesis_subject(model) else {})
        table_path = files.write_rows(table, out / "durations.csv")
        results = [r for _, r in cases]
        if rises is not None:
            rows = comparison_rows(results[0], rises)
            files.write_rows(rows, out / "recording_comparison.csv")
            comparison = {"rises": len(rises), "rows": rows, "ik_folder": str(step.compare)}
        if len(results) > 1:
            labels = [c for c, _ in cases]
            save_figure(files.joint_figure(results, "q", labels), out, "joint_angles")
            save_figure(files.joint_figure(results, "tau", labels), out, "joint_torques")
    entries = []
    for case, result in cases:
        folder = out / case
        files.write_case(result, folder)
        entries.append(_case_entry(result, case))
    if step.percentiles:
        requirements = out / "requirements"
        requirements.mkdir(exist_ok=True)
        for case, result in cases:
            files.write_requirements(result, requirements / f"{case}.json")
    converged = all(r.converged for _, r in cases)
    payload = {
        "converged": converged,
        "cases": entries,
        "durations_table": table_path.name,
        "wall_s": time.perf_counter() - started,
    }
    if not step.percentiles and rises is not None:
        payload["recording_comparison"] = comparison
    if len(entries) == 1:
        single = entries[0]
        payload.update(
            {
                key: single[key]
                for key in (
                    "phase_durations_s",
                    "iterations",
                    "max_constraint_violation",
                    "peak_torques_nm",
                    "peak_support_forces_n",
                    "max_interval_error_rad",
                )
            }
        )
    else:
        payload["iterations"] = int(np.sum([e["iterations"] for e in entries]))
        payload["max_constraint_violation"] = max(e["max_constraint_violation"] for e in entries)
    path = write_results(out, NAME, payload)
    reporter.progress(f"wrote {path}")
    return payload


def _is_thesis_subject(model) -> bool:
    return model.subject.name == "elderly-male-p50"


def _run_percentiles(step: SitToStandStepSettings, reporter: Reporter):
    models = [build_sts_model(preset(name)) for name in PERCENTILE_SUBJECTS]
    done = []

    def progress(result):
        done.append(result)
        _report_case(reporter, PERCENTILE_SUBJECTS[len(done) - 1], result)

    level = (
        MobilityLevel.MODERATELY_IMPAIRED
        if step.level is MobilityLevel.MODERATELY_IMPAIRED
        else MobilityLevel.SEVERELY_IMPAIRED
    )
    reporter.progress(f"solving the assisted ({level}) rising of the six percentile subjects ...")
    results = solve_series(models, level, step.problem, progress, reporter.solver_progress())
    return list(zip(PERCENTILE_SUBJECTS, results, strict=True))
