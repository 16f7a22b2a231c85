"""``humoc reconstruct``: the reconstruction step (:mod:`humoc.workflows.reconstruction`) on the
command line, with the inverse kinematics into DIR/ik first unless ``--ik`` names a folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from humoc.anthropometry import PROSTHETIC_SHANKS
from humoc.cli.common import EXIT_FAILURE, EXIT_OK, add_common, codegen_setting
from humoc.mocap.loading import marker_choice
from humoc.model import Side
from humoc.ocp import Ipopt
from humoc.studies.gait_reconstruction import (
    COM_FORCE_WEIGHT,
    DEFAULT_TORQUE_LIMIT_NM,
    FORCE_RATE_REGULARISATION,
    FOREFOOT_CONTACTS,
    SEQUENCES,
    TRANSLATION_WEIGHT,
    HeelContact,
    HeelStrikeTiming,
    ReconstructionSettings,
)
from humoc.workflows import WORKFLOWS, reconstruction
from humoc.workflows.ik import IKSettings
from humoc.workflows.output import Reporter, prepare_output_folder

NAME = reconstruction.NAME


def add_parser(commands) -> argparse.ArgumentParser:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Fit the scaled 34-DoF gait model to the inverse kinematics of whole "
        "strides by least-squares optimal control with rigid flat feet, heel- and toe-strike "
        "impacts and unilateral contacts (Fig. 5.2). Writes the reconstructed motion "
        "(reconstruction.mot/.sto, solution.json), the ground forces against the plates "
        "(grf_validation.csv), gait_parameters.csv, orbital_energy.csv, figures and "
        "results.json.",
        epilog="example:\n  humoc reconstruct walk.c3d --static static.c3d --out out/recon",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("trial", type=Path, help="the walk: .c3d, or .trc with --forces")
    parser.add_argument(
        "--forces",
        type=Path,
        metavar="MOT",
        help="with a .trc: the ground reactions recorded with it (.mot/.sto, same clock and "
        "lab axes), the plates of the validation and of the events",
    )
    parser.add_argument("--static", type=Path, help="static trial for scaling")
    parser.add_argument("--ik", type=Path, metavar="DIR", help="use this humoc ik folder")
    parser.add_argument("--mass", type=float, metavar="KG", help="body mass (default: file's)")
    parser.add_argument("--height", type=float, metavar="M", help="body height (default: file's)")
    parser.add_argument(
        "--sex",
        choices=("female", "male", "unspecified"),
        help="de Leva table (default: the file's, else the mean of both, reported)",
    )
    parser.add_argument("--marker-map", metavar="FILE", help="label renaming (see humoc ik)")
    parser.add_argument("--marker-set", metavar="NAME|FILE", help="marker set (see humoc ik)")
    parser.add_argument(
        "--strides",
        type=int,
        default=1,
        metavar="N",
        help="consecutive strides, solved as one problem (default 1)",
    )
    parser.add_argument(
        "--one-by-one",
        action="store_true",
        help="with --strides N: solve the strides one after another, each on its own",
    )
    parser.add_argument(
        "--start",
        type=float,
        metavar="S",
        help="first toe off of the stride [s] (default: "
        "the stride with the most force-plate events)",
    )
    parser.add_argument(
        "--events",
        choices=[t.value for t in reconstruction.EventTiming],
        default=reconstruction.EventTiming.PLATES.value,
        help="plates (default): switches timed by the plates' events (within 5 ms), the file's "
        "events elsewhere; kinematics: by the kinematic detection alone (no plate timing)",
    )
    parser.add_argument(
        "--sequence",
        choices=sorted(SEQUENCES),
        default=ReconstructionSettings.sequence,
        help="hallux-push-off (default): the 12 stages of Fig. 5.2 with each trailing foot "
        "pushing off on its medial forefoot point alone; thesis: Fig. 5.2 as drawn; flat: flat "
        "feet only (6 stages)",
    )
    parser.add_argument(
        "--forefoot",
        choices=FOREFOOT_CONTACTS,
        default=ReconstructionSettings.forefoot_contact,
        help="how the stance foot touches the floor once its heel is off: hinge (default): "
        "about its metatarsophalangeal joints, fitted to the inverse kinematics (toes flat on "
        "the floor); sole: on its hallux and Meta5 points at the metatarsal heads (the thesis)",
    )
    parser.add_argument(
        "--heel-contact",
        choices=[str(c) for c in HeelContact],
        default=str(ReconstructionSettings.heel_contact),
        help="what the foot stands on from heel strike to foot flat: ankle (default): the heel "
        "point below the ankle; fitted: a point behind it that the inverse kinematics keeps "
        "most still then (docs/reconstruction.md, 'Why walks deviate from IK')",
    )
    parser.add_argument(
        "--heel-strike-timing",
        choices=[str(c) for c in HeelStrikeTiming],
        default=str(ReconstructionSettings.heel_strike_timing),
        help="ik-contact (default): kinematic heel strikes moved to where the inverse "
        "kinematics' foot touches the floor (plate and file events kept); events: heel strikes "
        "as detected (docs/reconstruction.md, 'Why walks deviate from IK')",
    )
    parser.add_argument(
        "--torque-limit",
        type=float,
        default=DEFAULT_TORQUE_LIMIT_NM,
        metavar="NM",
        help="joint torque bound [N m] (default %(default)s; Table B.3: 50)",
    )
    parser.add_argument(
        "--marker-weight", type=float, default=0.0, help="extra marker tracking weight [1/m]"
    )
    parser.add_argument(
        "--grf-weight", type=float, default=0.0, help="extra vertical GRF tracking weight [1/BW]"
    )
    for flag, default, meaning in (
        (
            "--com-force-weight",
            COM_FORCE_WEIGHT,
            "track the ground force the IK's centre of mass implies, m (a_com + g) [1/BW]; 0: off",
        ),
        (
            "--translation-weight",
            TRANSLATION_WEIGHT,
            "tracking weight of the pelvis translations [1/m] against the rotations' 1 [1/rad]",
        ),
        ("--impulse-weight", 0.0, "squared impact impulses [1/(BW s)^2]; 0: not charged"),
        (
            "--force-rate-weight",
            FORCE_RATE_REGULARISATION,
            "squared rate of each foot's ground force [1/((BW/s)^2 s)]",
        ),
    ):
        parser.add_argument(
            flag, type=float, default=default, metavar="W", help=f"{meaning} (default %(default)s)"
        )
    parser.add_argument(
        "--prosthesis",
        metavar="NAME",
        help="reconstruct with the prosthetic variant of §5.1: one shank with the measured "
        f"parameters of Table 5.3 ({', '.join(sorted(PROSTHETIC_SHANKS))}), head, shoulders "
        "and elbows rigid (23 DoFs)",
    )
    parser.add_argument(
        "--prosthesis-side",
        choices=[str(s) for s in Side],
        default=str(Side.LEFT),
        help="the prosthetic side (default left, the thesis's)",
    )
    parser.add_argument(
        "--elbows-free",
        action="store_true",
        help="with --prosthesis: keep the elbows free (25 DoFs, the thesis's count)",
    )
    parser.add_argument("--max-iterations", type=int, default=500, help="IPOPT iterations")
    parser.add_argument("--threads", type=int, default=1, help="threads for node functions")
    derivatives = parser.add_mutually_exclusive_group()
    derivatives.add_argument(
        "--codegen",
        action="store_true",
        help="compile the node derivatives to C, cached (minutes into an empty cache); "
        "default: use them when `humoc prepare` cached all that the stride needs",
    )
    derivatives.add_argument(
        "--no-codegen",
        action="store_true",
        help="CasADi's own derivatives even where compiled ones are cached",
    )
    add_common(parser, needs_out=True)
    return parser


def settings_from(args) -> reconstruction.ReconstructionStepSettings:
    problem = ReconstructionSettings(
        sequence=args.sequence,
        forefoot_contact=args.forefoot,
        heel_contact=args.heel_contact,
        heel_strike_timing=args.heel_strike_timing,
        torque_limit_nm=args.torque_limit,
        marker_weight=args.marker_weight,
        grf_weight=args.grf_weight,
        com_force_weight=args.com_force_weight,
        force_rate_regularisation=args.force_rate_weight,
        translation_weight=args.translation_weight,
        impulse_regularisation=args.impulse_weight,
    )
    return reconstruction.ReconstructionStepSettings(
        problem=problem,
        strides=args.strides,
        start_s=args.start,
        one_by_one=args.one_by_one,
        marker_map=marker_choice(args.marker_map, args.marker_set),
        prosthesis=args.prosthesis,
        prosthesis_side=args.prosthesis_side,
        elbows_free=args.elbows_free,
        event_timing=args.events,
    )


def run(args, reporter: Reporter) -> int:
    settings = settings_from(args)
    ik_settings = IKSettings(
        mass_kg=args.mass,
        height_m=args.height,
        sex=args.sex,
        marker_map=marker_choice(args.marker_map, args.marker_set),
        joint_range="gait",  # the bounds of the reconstruction's problem
    )
    out = prepare_output_folder(args.out, args.force)
    results = WORKFLOWS[NAME].run(
        args.trial,
        out,
        settings,
        ik_path=args.ik,
        static=args.static,
        ik_settings=ik_settings,
        forces=args.forces,
        reporter=reporter,
        solver=Ipopt(max_iterations=args.max_iterations),
        parallel_threads=args.threads,
        codegen=codegen_setting(args),
    )
    return EXIT_OK if results["converged"] else EXIT_FAILURE
