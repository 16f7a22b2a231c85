"""``humoc``: one command with a subcommand per job.

Exit status: 0 success; 1 an unexpected failure (a bug: please report it with ``--debug``
output); 2 bad input (an unknown option, an implausible value, an output folder that already
holds files). Every command that produces results writes them under ``--out DIR`` together
with ``DIR/results.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback

from humoc.anthropometry import PROSTHETIC_SHANKS, segment_table
from humoc.batch import demo as demo_step
from humoc.cli import analyze, batch, design, ik, prepare, reconstruct, report, sts, synthetic
from humoc.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILURE,
    EXIT_OK,
    add_common,
    add_subject,
    subject_from,
)
from humoc.errors import InputError
from humoc.model import ModelKind
from humoc.workflows import WORKFLOWS, ModelSettings
from humoc.workflows.models import anthropometry_json, format_segment_table
from humoc.workflows.output import Reporter, prepare_output_folder

# Subcommands kept in their own modules (see humoc.cli.common).
COMMAND_MODULES: tuple = (synthetic, ik, analyze, reconstruct, sts, design, report, batch, prepare)

EXAMPLES = """examples:
  humoc anthropometry --sex male --height 1.705 --mass 75.3 --age-group elderly
  humoc anthropometry --subject elderly-female-p20 --json
  humoc model --kind gait3d --sex female --height 1.68 --mass 54.1 --out out/gait
  humoc model --kind sts2d --subject elderly-male-p50 --out out/sts
  humoc demo --out out
"""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="humoc",
        description="Human motion optimal control: anthropometry and multibody human models.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    anthropometry = commands.add_parser(
        "anthropometry",
        help=WORKFLOWS["anthropometry"].summary,
        description="Print the segment table: length, mass, COM from the proximal joint, "
        "radii of gyration and principal moments of inertia (SI units).",
    )
    add_subject(anthropometry)
    anthropometry.add_argument("--json", action="store_true", help="print one JSON object")
    add_common(anthropometry, needs_out=False)

    model = commands.add_parser(
        "model",
        help=WORKFLOWS["model"].summary,
        description="Build a human model and write DIR/<kind>.bioMod and DIR/results.json "
        "(DoF names, bounds, contact points, markers).",
    )
    model.add_argument("--kind", required=True, choices=[str(k) for k in ModelKind])
    add_subject(model)
    model.add_argument(
        "--prosthesis",
        choices=sorted(PROSTHETIC_SHANKS),
        default="transfem-gen1",
        help="prosthetic shank of Table 5.3 (prosthetic3d only)",
    )
    model.add_argument(
        "--torque-limit",
        type=float,
        default=50.0,
        metavar="NM",
        help="joint torque bound of Table B.3 for the 3D models [N m]",
    )
    add_common(model, needs_out=True)

    demo = commands.add_parser(
        "demo",
        help="the main job on built-in subjects, ending in an HTML report",
        description="Build the elderly 50th-percentile male sit-to-stand model and the 3D gait "
        "model of the average young adult male (segment tables, bioMod files); generate a "
        "synthetic walking trial (DIR/synthetic), run inverse kinematics (DIR/ik), the "
        "stability analysis (DIR/analyze) and the dynamic reconstruction of a stride "
        "(DIR/reconstruct) on it, the sit-to-stand of the three mobility levels (DIR/sts), "
        "and write the report DIR/report.html (a few minutes).",
    )
    demo.add_argument(
        "--models-only", action="store_true", help="only the models (a second or two)"
    )
    add_common(demo, needs_out=True)
    for module in COMMAND_MODULES:
        module.add_parser(commands)
    return parser


def _run_anthropometry(args, reporter: Reporter) -> int:
    subject = subject_from(args)
    table = segment_table(subject)
    out = prepare_output_folder(args.out, args.force) if args.out else None
    if args.json:
        reporter.result(json.dumps(anthropometry_json(table), indent=2))
    else:
        reporter.result(format_segment_table(table))
    if out:
        WORKFLOWS["anthropometry"].run(subject, out, reporter=reporter)
    return EXIT_OK


def _run_model(args, reporter: Reporter) -> int:
    subject = subject_from(args)
    settings = ModelSettings(
        kind=args.kind, prosthesis=args.prosthesis, torque_limit_nm=args.torque_limit
    )
    out = prepare_output_folder(args.out, args.force)
    WORKFLOWS["model"].run(subject, out, settings, reporter)
    return EXIT_OK


def _run_demo(args, reporter: Reporter) -> int:
    out = prepare_output_folder(args.out, args.force)
    results = demo_step.demo_folder(out, demo_step.DemoSettings(args.models_only), reporter)
    failed = [name for name, code in results["steps"].items() if code != EXIT_OK]
    if failed:
        reporter.error(f"demo steps failed: {', '.join(failed)}")
        return EXIT_FAILURE
    return EXIT_OK


_COMMANDS = {"anthropometry": _run_anthropometry, "model": _run_model, "demo": _run_demo}
_COMMANDS.update({module.NAME: module.run for module in COMMAND_MODULES})


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    reporter = Reporter(quiet=args.quiet, log=getattr(args, "log", None))
    try:
        return _COMMANDS[args.command](args, reporter)
    except InputError as error:
        reporter.error(str(error))
        return EXIT_BAD_INPUT
    except Exception as error:  # noqa: BLE001 - the last line of defence of the command line
        if args.debug:
            traceback.print_exc()
        reporter.error(f"unexpected failure: {error!r} (rerun with --debug and report it)")
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
