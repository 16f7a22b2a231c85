"""``humoc ik``: the inverse-kinematics step (:mod:`humoc.workflows.ik`) on the command line."""

from __future__ import annotations

import argparse
from pathlib import Path

from humoc.cli.common import EXIT_OK, add_common
from humoc.errors import InputError
from humoc.mocap.inverse_kinematics import JointRange
from humoc.mocap.loading import marker_choice
from humoc.workflows import WORKFLOWS, ik
from humoc.workflows.output import Reporter, prepare_output_folder

NAME = ik.NAME


def add_parser(commands) -> argparse.ArgumentParser:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Inverse kinematics of a C3D or TRC recording with the 34-DoF gait model, "
        "scaled to the subject from a static trial. Writes DIR/ik.mot (joint angles, degrees), "
        "ik_residuals.csv, ik_marker_residuals.sto, events.csv, model.bioMod, model.json and "
        "results.json.",
    )
    parser.add_argument("trial", type=Path, help="the motion: .c3d or .trc")
    parser.add_argument("--static", type=Path, help="static trial for scaling (.c3d or .trc)")
    parser.add_argument(
        "--forces", type=Path, help="ground-reaction .mot/.sto of a TRC trial (weighs the subject)"
    )
    parser.add_argument(
        "--mass", type=float, metavar="KG", help="body mass (default: the file's, else the plates')"
    )
    parser.add_argument(
        "--height", type=float, metavar="M", help="body height (default: the file's, else markers')"
    )
    parser.add_argument(
        "--sex",
        choices=("female", "male", "unspecified"),
        help="de Leva table (default: the file's, else the mean of both, reported)",
    )
    parser.add_argument(
        "--marker-map", metavar="FILE", help="JSON/CSV renaming of labels, or a bundled map name"
    )
    parser.add_argument(
        "--marker-set",
        metavar="NAME|FILE",
        help="marker-set definition (default: recognised from the labels; docs/mocap.md)",
    )
    parser.add_argument(
        "--range",
        dest="joint_range",
        choices=[*(str(r) for r in JointRange), ik.AUTO_RANGE],
        default=ik.AUTO_RANGE,
        help="joint bounds: Table B.1 (gait), wider anatomical ranges (sit-to-stand), or auto "
        "(default): gait, then anatomical when a hip or knee flexion or the trunk tilt sits at "
        "its gait bound in more than 20 %% of the frames",
    )
    parser.add_argument(
        "--body",
        choices=[str(b) for b in ik.IKBody],
        default=str(ik.IKBody.AUTO),
        help="lower: arm and head markers weighted out, those joints held (auto: lower when "
        "the trial lacks Plug-in-Gait's upper-body markers)",
    )
    parser.add_argument(
        "--cutoff", type=float, default=6.0, metavar="HZ", help="marker low-pass (0: none)"
    )
    parser.add_argument("--frames", metavar="START:STOP", help="a window of frames only")
    add_common(parser, needs_out=True)
    return parser


def settings_from(args) -> ik.IKSettings:
    return ik.IKSettings(
        mass_kg=args.mass,
        height_m=args.height,
        sex=args.sex,
        marker_map=marker_choice(args.marker_map, args.marker_set),
        joint_range=args.joint_range,
        body=args.body,
        cutoff_hz=args.cutoff,
        frames=ik.parse_frames(args.frames),
    )


def run(args, reporter: Reporter) -> int:
    settings = settings_from(args)
    existed = args.out.exists()
    out = prepare_output_folder(args.out, args.force)
    try:
        WORKFLOWS[NAME].run(
            args.trial, out, settings, static=args.static, forces=args.forces, reporter=reporter
        )
    except InputError:
        if not existed and not any(out.iterdir()):
            out.rmdir()  # bad input leaves no folder behind
        raise
    return EXIT_OK
