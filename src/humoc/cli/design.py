"""``humoc design``: the design step (:mod:`humoc.workflows.design`) on the command line."""

from __future__ import annotations

from pathlib import Path

from humoc.cli.common import EXIT_FAILURE, EXIT_OK, add_common
from humoc.studies.device_design import DEVICES, Device
from humoc.workflows import WORKFLOWS, design
from humoc.workflows.output import Reporter, prepare_output_folder

NAME = design.NAME


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Optimise the lever lengths and joint positions of a sit-to-stand "
        "assistance device so that it follows the support trajectories and applies the "
        "support forces of every requirements file with the least squared torque (7.3) or "
        "torque and actuator lever arms (7.5). nurse: severely impaired subjects (trunk, "
        "forearm and knee supports); rollator: moderately impaired subjects (a handle).",
        epilog="examples:\n  humoc sts --percentiles --out out/sts\n"
        "  humoc design nurse --requirements out/sts/requirements --out out/nurse",
    )
    parser.add_argument("device", choices=[str(d) for d in Device], help="which device")
    parser.add_argument(
        "--requirements",
        type=Path,
        required=True,
        metavar="DIR",
        help="folder of requirements files (humoc-sts-requirements, one per subject)",
    )
    add_common(parser, needs_out=True)


def run(args, reporter: Reporter) -> int:
    settings = design.DesignSettings(device=args.device)
    design_class = DEVICES[settings.device]
    # the requirements are read before the folder is made, so that bad input leaves no folder
    design.load_scenarios(args.requirements, design_class.level)
    out = prepare_output_folder(args.out, args.force)
    results = WORKFLOWS[NAME].run(args.requirements, out, settings, reporter)
    if not results["converged"]:
        reporter.error("a design problem did not converge: results.json says converged=false")
        return EXIT_FAILURE
    return EXIT_OK
