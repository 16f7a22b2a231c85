"""Options and helpers shared by the subcommands of ``humoc``.

A subcommand lives in its own module of this package with ``NAME`` (the name of its workflow
step in :data:`humoc.workflows.WORKFLOWS`), ``add_parser(commands)`` and
``run(args, reporter) -> int``: it parses the arguments, builds the step's settings, calls the
workflow function and turns the outcome into an exit status. It is listed in
``humoc.cli.main.COMMAND_MODULES``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humoc.anthropometry import PRESETS, Subject, preset
from humoc.anthropometry.subject import parse_age_group, parse_sex
from humoc.errors import InputError
from humoc.ocp.codegen import CACHED

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


def add_common(parser: argparse.ArgumentParser, needs_out: bool) -> None:
    parser.add_argument(
        "--out",
        type=Path,
        required=needs_out,
        metavar="DIR",
        help="folder for the results and results.json",
    )
    parser.add_argument(
        "--force", action="store_true", help="overwrite humoc's files in an existing --out folder"
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress output (errors are still shown)"
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on failure")
    parser.add_argument(
        "--log",
        type=log_file,
        metavar="FILE",
        help="also append progress and errors, with UTC times, to FILE",
    )


def add_subject(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("subject (a preset, or sex, height and mass)")
    group.add_argument(
        "--subject",
        metavar="PRESET",
        choices=sorted(PRESETS),
        help="a named subject: " + ", ".join(PRESETS),
    )
    group.add_argument("--sex", help="female, male or unspecified (the mean of both tables)")
    group.add_argument("--height", type=float, metavar="M", help="body height [m]")
    group.add_argument("--mass", type=float, metavar="KG", help="body mass [kg]")
    group.add_argument(
        "--age-group",
        default=None,
        metavar="GROUP",
        help="adult (de Leva, default) or elderly (thesis regression)",
    )


def subject_from(args) -> Subject:
    if args.subject:
        base = preset(args.subject)
        if args.age_group:
            return Subject(
                base.sex, base.height_m, base.mass_kg, parse_age_group(args.age_group), base.name
            )
        return base
    missing = [
        flag
        for flag, value in (("--sex", args.sex), ("--height", args.height), ("--mass", args.mass))
        if value is None
    ]
    if missing:
        raise InputError(
            missing[0], "is required", "give --sex, --height and --mass, or --subject PRESET"
        )
    return Subject(
        sex=parse_sex(args.sex, "--sex"),
        height_m=args.height,
        mass_kg=args.mass,
        age_group=parse_age_group(args.age_group or "adult", "--age-group"),
    )


def log_file(text: str) -> Path:
    """The ``--log FILE`` argument: a path whose file can be appended to (created here)."""
    path = Path(text)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("a", encoding="utf-8"):
            pass
    except OSError as error:
        raise argparse.ArgumentTypeError(f"cannot write {path} ({error.strerror})") from None
    return path


def codegen_setting(args) -> bool | str:
    """The solve's ``codegen`` from ``--codegen`` (True) and ``--no-codegen`` (False);
    neither: ``"cached"``, compiled node derivatives where ``humoc prepare`` cached them all."""
    if args.codegen:
        return True
    return False if args.no_codegen else CACHED
