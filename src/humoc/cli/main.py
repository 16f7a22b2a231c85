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
from pathlib import Path

from humoc.anthropometry import (
    PROSTHETIC_SHANKS,
    SegmentTable,
    Subject,
    preset,
    segment_table,
)
from humoc.cli import analyze, batch, design, ik, prepare, reconstruct, report, sts, synthetic
from humoc.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILURE,
    EXIT_OK,
    add_common,
    add_subject,
    subject_from,
)
from humoc.cli.output import Reporter, prepare_output_folder, write_results
from humoc.errors import InputError
from humoc.model import (
    HumanModel,
    ModelKind,
    build_gait_model,
    build_prosthetic_model,
    build_sts_model,
    write_biomod,
)
from humoc.report import write_report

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
        help="segment table of a subject (thesis section 2.4)",
        description="Print the segment table: length, mass, COM from the proximal joint, "
        "radii of gyration and principal moments of inertia (SI units).",
    )
    add_subject(anthropometry)
    anthropometry.add_argument("--json", action="store_true", help="print one JSON object")
    add_common(anthropometry, needs_out=False)

    model = commands.add_parser(
        "model",
        help="write a human model as bioMod",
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
        "and write the report DIR/report.html (about two minutes).",
    )
    demo.add_argument(
        "--models-only", action="store_true", help="only the models (a second or two)"
    )
    add_common(demo, needs_out=True)
    for module in COMMAND_MODULES:
        module.add_parser(commands)
    return parser


def format_segment_table(table: SegmentTable) -> str:
    """A fixed-width text table of every segment (SI units)."""
    s = table.subject
    lines = [
        f"subject: {s.name or '-'} {s.sex}, {s.age_group}, height {s.height_m:.4g} m, "
        f"mass {s.mass_kg:.4g} kg",
    ]
    if s.age_group == "elderly":
        lines.append(
            f"reconstructed adult height {table.adult_height_m:.4f} m (eq. 2.35), "
            f"adult mass {table.adult_mass_kg:.3f} kg (eq. 2.37)"
        )
    lines.append(
        f"foot height {table.foot_height_m:.4f} m; segment masses sum to "
        f"{table.total_mass_kg:.3f} kg (arms and legs counted twice)"
    )
    header = (
        f"{'segment':<12}{'length m':>10}{'mass kg':>9}{'com m':>8}"
        f"{'r_x m':>8}{'r_y m':>8}{'r_z m':>8}{'I_x kgm2':>10}{'I_y kgm2':>10}{'I_z kgm2':>10}"
    )
    lines += [header, "-" * len(header)]
    for name, p in table.segments.items():
        radii = "".join(f"{r:8.4f}" for r in p.radii_of_gyration_m)
        inertia = "".join(f"{i:10.5f}" for i in p.inertia_kgm2)
        lines.append(f"{name:<12}{p.length_m:10.4f}{p.mass_kg:9.3f}{p.com_m:8.4f}{radii}{inertia}")
    return "\n".join(lines)


def anthropometry_json(table: SegmentTable) -> dict:
    return {
        "subject": table.subject.to_dict(),
        "adult_height_m": table.adult_height_m,
        "adult_mass_kg": table.adult_mass_kg,
        "foot_height_m": table.foot_height_m,
        "total_mass_kg": table.total_mass_kg,
        "segments": {
            name: {
                "length_m": p.length_m,
                "mass_kg": p.mass_kg,
                "com_m": p.com_m,
                "radii_of_gyration_m": list(p.radii_of_gyration_m),
                "inertia_kgm2": list(p.inertia_kgm2),
            }
            for name, p in table.segments.items()
        },
    }


def _run_anthropometry(args, reporter: Reporter) -> int:
    table = segment_table(subject_from(args))
    out = prepare_output_folder(args.out, args.force) if args.out else None
    if args.json:
        reporter.result(json.dumps(anthropometry_json(table), indent=2))
    else:
        reporter.result(format_segment_table(table))
    if out:
        path = write_results(out, "anthropometry", anthropometry_json(table))
        reporter.progress(f"wrote {path}")
    return EXIT_OK


def build_model(
    kind: str, subject: Subject, prosthesis: str = "transfem-gen1", torque_limit_nm: float = 50.0
) -> HumanModel:
    kind = ModelKind(kind)
    if kind is ModelKind.GAIT3D:
        return build_gait_model(subject, torque_limit_nm=torque_limit_nm)
    if kind is ModelKind.PROSTHETIC3D:
        return build_prosthetic_model(
            subject, PROSTHETIC_SHANKS[prosthesis], torque_limit_nm=torque_limit_nm
        )
    return build_sts_model(subject)


def _write_model(model: HumanModel, out: Path, reporter: Reporter) -> dict:
    path = write_biomod(model.tree, out / f"{model.kind}.bioMod", title=model.name)
    reporter.progress(f"wrote {path}")
    return {"biomod": path.name, **model.to_dict()}


def _run_model(args, reporter: Reporter) -> int:
    subject = subject_from(args)
    model = build_model(args.kind, subject, args.prosthesis, args.torque_limit)
    out = prepare_output_folder(args.out, args.force)
    entry = _write_model(model, out, reporter)
    path = write_results(out, "model", {"model": entry})
    reporter.progress(
        f"{model.kind}: {model.nq} DoFs, {len(model.tree.contact_points)} contact "
        f"points, {len(model.tree.markers)} markers; wrote {path}"
    )
    return EXIT_OK


def _run_demo(args, reporter: Reporter) -> int:
    out = prepare_output_folder(args.out, args.force)
    models = [
        build_sts_model(preset("elderly-male-p50")),
        build_gait_model(preset("adult-male-average")),
    ]
    entries = []
    for model in models:
        reporter.result(f"\n== {model.kind}: {model.nq} DoFs ==")
        reporter.result(format_segment_table(model.segment_table))
        entries.append(_write_model(model, out, reporter))
    steps = {} if args.models_only else _demo_pipeline(out, args, reporter)
    path = write_results(out, "demo", {"models": entries, "steps": steps})
    reporter.progress(f"wrote {path}")
    if not args.models_only:
        report_path = write_report([out], out / "report.html")
        reporter.result(f"\nreport: {report_path.resolve()}")
    failed = [name for name, code in steps.items() if code != EXIT_OK]
    if failed:
        reporter.error(f"demo steps failed: {', '.join(failed)}")
        return EXIT_FAILURE
    return EXIT_OK


def _demo_pipeline(out: Path, args, reporter: Reporter) -> dict[str, int]:
    """Synthetic walk -> ik -> analyze and reconstruct, sit-to-stand levels; exit status per
    step."""
    common = ["--force"] + (["--quiet"] if args.quiet else [])
    steps = {
        "synthetic": ["synthetic", "--out", str(out / "synthetic")],
        "ik": [
            "ik",
            str(out / "synthetic" / "walk.c3d"),
            "--static",
            str(out / "synthetic" / "static.c3d"),
            "--sex",
            "male",
            "--out",
            str(out / "ik"),
        ],
        "analyze": ["analyze", str(out / "ik"), "--out", str(out / "analyze")],
        "reconstruct": [
            "reconstruct",
            str(out / "synthetic" / "walk.c3d"),
            "--ik",
            str(out / "ik"),
            "--out",
            str(out / "reconstruct"),
        ],
        "sts": ["sts", "--level", "all", "--out", str(out / "sts")],
    }
    codes = {}
    parser = build_parser()
    for name, argv in steps.items():
        reporter.result(f"\n== humoc {' '.join(argv)} ==")
        step_args = parser.parse_args(argv + common)
        codes[name] = _COMMANDS[step_args.command](step_args, reporter)
        if codes[name] != EXIT_OK and name in ("synthetic", "ik"):
            break  # analyze and reconstruct need both
    return codes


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
