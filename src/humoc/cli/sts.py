"""``humoc sts``: optimal sit-to-stand of the planar 8-DoF model (thesis Chapter 6).

One mobility level for one subject, all three levels side by side (``--level all``, Table 6.2,
Figs. 6.6-6.7), or the assisted rising of the six percentile subjects of Table 6.3
(``--percentiles``, Table 6.4, Fig. 6.8), whose support trajectories and forces are written as
requirements files for device design.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from humoc.anthropometry import PERCENTILE_SUBJECTS, preset
from humoc.cli.common import EXIT_FAILURE, EXIT_OK, add_common, add_subject, subject_from
from humoc.cli.output import Reporter, prepare_output_folder, write_results
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.figures import save_figure
from humoc.mocap import load_ik_result
from humoc.model import build_sts_model
from humoc.ocp import Formulation
from humoc.studies import sit_to_stand_files as files
from humoc.studies.sit_to_stand import (
    THESIS_INTERVALS,
    THESIS_TABLE_6_2,
    THESIS_TABLE_6_4,
    MobilityLevel,
    ProblemVariant,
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

NAME = "sts"
LEVELS = [str(level) for level in MobilityLevel]


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help="optimal sit-to-stand (thesis ch. 6)",
        description="Predict sit-to-stand motions by two-phase optimal control (preparation on "
        "the chair, transfer to upright standing) with the weights of Table 6.1. The subject "
        "defaults to the 50th-percentile elderly male; --sex/--height/--mass use the elderly "
        "regression unless --age-group adult is given.",
        epilog="examples:\n  humoc sts --level unimpaired --out out/sts\n"
        "  humoc sts --level all --subject elderly-female-p50 --out out/levels\n"
        "  humoc sts --percentiles --out out/requirements",
    )
    parser.add_argument(
        "--level", choices=[*LEVELS, "all"], default="unimpaired", help="mobility level"
    )
    parser.add_argument(
        "--percentiles",
        action="store_true",
        help="the assisted rising of the six subjects of Table 6.3: severely impaired, or "
        "moderately impaired (a handle, §7.3) with --level moderately-impaired",
    )
    add_subject(parser)
    parser.add_argument(
        "--seat-height",
        type=float,
        metavar="M",
        help="seat height [m] (default: thighs horizontal with the knees above the toes)",
    )
    parser.add_argument(
        "--compare",
        type=Path,
        metavar="IK_DIR",
        help="a humoc ik folder of a recorded sit-to-stand: predict for its subject, seated "
        "with the recorded knee flexion, and compare durations and joint ranges",
    )
    parser.add_argument(
        "--intervals",
        type=int,
        nargs=2,
        metavar=("PREPARATION", "TRANSFER"),
        default=None,
        help=f"shooting intervals of the two phases (default {list(SitToStandSettings().intervals)}"
        f", with --problem thesis {list(THESIS_INTERVALS)})",
    )
    parser.add_argument(
        "--problem",
        choices=[str(p) for p in ProblemVariant],
        default=str(ProblemVariant.DEFAULT),
        help="default: (6.2a) plus a cost per second and phases of at most 1.2 s; thesis: "
        "(6.2a) and §6.2 as written, phases within 0.1-3 s (see docs/sit-to-stand.md)",
    )
    parser.add_argument(
        "--formulation",
        choices=[str(Formulation.IMPLICIT), str(Formulation.IMPLICIT_SIMPSON)],
        default=str(Formulation.IMPLICIT),
        help="dynamics at the nodes (default) or also at interval midpoints (fourth order, "
        "about three times slower; a check of the default: see docs/sit-to-stand.md)",
    )
    add_common(parser, needs_out=True)


def _subject(args):
    if args.subject is None and args.sex is None and args.height is None and args.mass is None:
        return preset("elderly-male-p50")
    if args.subject is None and args.age_group is None:
        args.age_group = "elderly"
    return subject_from(args)


def _study(model, level, args, settings, knee_flexion=None) -> SitToStand:
    chair = None
    functions = ModelFunctions(model)
    if args.seat_height is not None:
        chair = chair_of_height(functions, args.seat_height)
    elif knee_flexion is not None:
        chair = chair_for_knee_flexion(functions, knee_flexion)
    return SitToStand(model, level, chair=chair, settings=settings)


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


def run(args, reporter: Reporter) -> int:
    existed = Path(args.out).exists()
    out = prepare_output_folder(args.out, args.force)
    try:
        return _run(args, out, reporter)
    except InputError:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # bad input leaves no folder that looks like a result
        raise


def _run(args, out: Path, reporter: Reporter) -> int:
    changes = {"formulation": Formulation(args.formulation)}
    if args.intervals is not None:
        changes["intervals"] = tuple(args.intervals)
    settings = SitToStandSettings.for_problem(ProblemVariant(args.problem), **changes)
    started = time.perf_counter()
    if args.percentiles:
        cases = _run_percentiles(args, out, settings, reporter)
        table = files.durations_rows(cases, THESIS_TABLE_6_4)
        table_path = files.write_rows(table, out / "durations.csv")
        results = [r for _, r in cases]
        save_figure(files.support_figure(results, [c for c, _ in cases]), out, "support")
    else:
        rises, knee_flexion = None, None
        if args.compare is not None:
            recording = load_ik_result(args.compare)
            rises = recorded_rises(recording.result)
            knee_flexion = seated_knee_flexion_rad(rises)
            subject = recording.model.subject
            reporter.progress(
                f"recording: {len(rises)} rises, seated knee flexion "
                f"{np.degrees(knee_flexion):.0f} deg"
            )
        else:
            subject = _subject(args)
        model = build_sts_model(subject)
        levels = LEVELS if args.level == "all" else [args.level]
        cases = []
        for level in levels:
            reporter.progress(f"solving {level} ...")
            study = _study(model, level, args, settings, knee_flexion)
            result = study.solve(progress=reporter.solver_progress())
            _report_case(reporter, level, result)
            cases.append((level, result))
        table = files.durations_rows(cases, THESIS_TABLE_6_2 if _is_thesis_subject(model) else {})
        table_path = files.write_rows(table, out / "durations.csv")
        results = [r for _, r in cases]
        if rises is not None:
            rows = comparison_rows(results[0], rises)
            files.write_rows(rows, out / "recording_comparison.csv")
            comparison = {"rises": len(rises), "rows": rows, "ik_folder": str(args.compare)}
        if len(results) > 1:
            labels = [c for c, _ in cases]
            save_figure(files.joint_figure(results, "q", labels), out, "joint_angles")
            save_figure(files.joint_figure(results, "tau", labels), out, "joint_torques")
    entries = []
    for case, result in cases:
        folder = out / case
        files.write_case(result, folder)
        entries.append(_case_entry(result, case))
    if args.percentiles:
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
    if not args.percentiles and rises is not None:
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
    if not converged:
        reporter.error("some cases did not converge: their files are marked converged=false")
        return EXIT_FAILURE
    return EXIT_OK


def _is_thesis_subject(model) -> bool:
    return model.subject.name == "elderly-male-p50"


def _run_percentiles(args, out: Path, settings, reporter: Reporter):
    models = [build_sts_model(preset(name)) for name in PERCENTILE_SUBJECTS]
    done = []

    def progress(result):
        done.append(result)
        _report_case(reporter, PERCENTILE_SUBJECTS[len(done) - 1], result)

    level = (
        MobilityLevel.MODERATELY_IMPAIRED
        if args.level == str(MobilityLevel.MODERATELY_IMPAIRED)
        else MobilityLevel.SEVERELY_IMPAIRED
    )
    reporter.progress(f"solving the assisted ({level}) rising of the six percentile subjects ...")
    results = solve_series(models, level, settings, progress, reporter.solver_progress())
    return list(zip(PERCENTILE_SUBJECTS, results, strict=True))
