"""``humoc sts``: the sit-to-stand step (:mod:`humoc.workflows.sit_to_stand`) on the command
line."""

from __future__ import annotations

from pathlib import Path

from humoc.anthropometry import preset
from humoc.cli.common import EXIT_FAILURE, EXIT_OK, add_common, add_subject, subject_from
from humoc.errors import InputError
from humoc.ocp import Formulation
from humoc.studies.sit_to_stand import THESIS_INTERVALS, ProblemVariant, SitToStandSettings
from humoc.workflows import WORKFLOWS, sit_to_stand
from humoc.workflows.output import Reporter, prepare_output_folder

NAME = sit_to_stand.NAME
LEVELS = sit_to_stand.LEVELS


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Predict sit-to-stand motions by two-phase optimal control (preparation on "
        "the chair, transfer to upright standing) with the weights of Table 6.1. The subject "
        "defaults to the 50th-percentile elderly male; --sex/--height/--mass use the elderly "
        "regression unless --age-group adult is given.",
        epilog="examples:\n  humoc sts --level unimpaired --out out/sts\n"
        "  humoc sts --level all --subject elderly-female-p50 --out out/levels\n"
        "  humoc sts --percentiles --out out/requirements",
    )
    parser.add_argument(
        "--level",
        choices=[*LEVELS, sit_to_stand.ALL_LEVELS],
        default="unimpaired",
        help="mobility level",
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
        return preset(sit_to_stand.DEFAULT_SUBJECT)
    if args.subject is None and args.age_group is None:
        args.age_group = "elderly"
    return subject_from(args)


def settings_from(args) -> sit_to_stand.SitToStandStepSettings:
    changes = {"formulation": Formulation(args.formulation)}
    if args.intervals is not None:
        changes["intervals"] = tuple(args.intervals)
    problem = SitToStandSettings.for_problem(ProblemVariant(args.problem), **changes)
    # the subject options count only for a prediction of one subject
    one_subject = not args.percentiles and args.compare is None
    subject = _subject(args) if one_subject else preset(sit_to_stand.DEFAULT_SUBJECT)
    return sit_to_stand.SitToStandStepSettings(
        level=args.level,
        percentiles=args.percentiles,
        subject=subject,
        seat_height_m=args.seat_height,
        compare=args.compare,
        problem=problem,
    )


def run(args, reporter: Reporter) -> int:
    existed = Path(args.out).exists()
    out = prepare_output_folder(args.out, args.force)
    try:
        results = WORKFLOWS[NAME].run(out, settings_from(args), reporter)
    except InputError:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()  # bad input leaves no folder that looks like a result
        raise
    if not results["converged"]:
        reporter.error("some cases did not converge: their files are marked converged=false")
        return EXIT_FAILURE
    return EXIT_OK
