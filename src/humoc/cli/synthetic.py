"""``humoc synthetic``: the synthetic step (:mod:`humoc.workflows.synthetic`) on the command
line."""

from __future__ import annotations

from humoc.anthropometry import preset
from humoc.cli.common import EXIT_OK, add_common, add_subject, subject_from
from humoc.workflows import WORKFLOWS, synthetic
from humoc.workflows.output import Reporter, prepare_output_folder

NAME = synthetic.NAME
DEFAULT_SUBJECT = synthetic.DEFAULT_SUBJECT


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Walk the 34-DoF gait model at a given speed and write its Plug-in-Gait "
        "markers, force plates and gait events as DIR/walk.c3d, a standing DIR/static.c3d and "
        "the true joint angles DIR/walk_truth.mot. Subject default: " + DEFAULT_SUBJECT + ".",
    )
    add_subject(parser)
    parser.add_argument("--speed", type=float, default=1.2, metavar="M/S", help="walking speed")
    parser.add_argument(
        "--duration", type=float, default=3.0, metavar="S", help="trial length (at most 3.3 s)"
    )
    add_common(parser, needs_out=True)


def run(args, reporter: Reporter) -> int:
    none_given = all(v is None for v in (args.subject, args.sex, args.height, args.mass))
    subject = preset(DEFAULT_SUBJECT) if none_given else subject_from(args)
    settings = synthetic.SyntheticSettings(
        subject=subject, speed_m_s=args.speed, duration_s=args.duration
    )
    out = prepare_output_folder(args.out, args.force)
    WORKFLOWS[NAME].run(out, settings, reporter)
    return EXIT_OK
