"""``humoc analyze MOTION --out DIR``: the analysis step (:mod:`humoc.workflows.analysis`) on
the command line."""

from __future__ import annotations

from pathlib import Path

from humoc.cli.common import EXIT_OK, add_common
from humoc.stability.analysis import COM_CUTOFF_HZ
from humoc.stability.gait import PendulumBase, PostImpact
from humoc.workflows import WORKFLOWS, analysis
from humoc.workflows.output import Reporter, prepare_output_folder

NAME = analysis.NAME


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Gait parameters, capture point, orbital energy, CoP/CMP/ZMP and margins of "
        "stability of a C3D or TRC trial. Writes CSV tables in the layout of the thesis's "
        "Tables 5.4-5.6, figures like Figs. 5.15-5.17 and DIR/results.json.",
    )
    parser.add_argument(
        "motion", type=Path, metavar="MOTION", help="a .c3d or .trc trial, or a humoc ik folder"
    )
    parser.add_argument(
        "--forces", type=Path, metavar="MOT", help="ground reactions recorded with a .trc"
    )
    parser.add_argument(
        "--post-impact",
        choices=[str(p) for p in PostImpact],
        default=str(PostImpact.HEEL_STRIKE),
        help="when the state after a heel strike is taken for Table 5.6 (default heel_strike)",
    )
    parser.add_argument(
        "--pendulum-base",
        choices=[str(p) for p in PendulumBase],
        default=str(PendulumBase.HEEL_STRIKE_LOCATION),
        help="LIPM base of each support phase (default: the heel strike location, Fig. 5.18)",
    )
    parser.add_argument(
        "--omega0",
        type=float,
        metavar="1/S",
        help="fixed pendulum eigenfrequency for the capture point (default: sqrt(g/z_com(t)))",
    )
    parser.add_argument(
        "--com-cutoff",
        type=float,
        default=COM_CUTOFF_HZ,
        metavar="HZ",
        help=f"low-pass cut-off for the COM before differentiation (default {COM_CUTOFF_HZ:g})",
    )
    parser.add_argument(
        "--mass",
        type=float,
        metavar="KG",
        help="body mass [kg] when the trial does not store it (for impulses and the FPE)",
    )
    add_common(parser, needs_out=True)


def run(args, reporter: Reporter) -> int:
    settings = analysis.AnalysisSettings(
        mass_kg=args.mass,
        post_impact=PostImpact(args.post_impact),
        pendulum_base=PendulumBase(args.pendulum_base),
        omega0_1_s=args.omega0,
        com_cutoff_hz=args.com_cutoff,
    )
    # the motion is read before the folder is made, so that bad input leaves no folder
    motion = analysis.load_motion(args.motion, args.forces, args.com_cutoff)
    out = prepare_output_folder(args.out, args.force)
    WORKFLOWS[NAME].run(motion, out, settings, reporter)
    return EXIT_OK
