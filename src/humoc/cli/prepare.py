"""``humoc prepare``: compile the reconstruction's node derivatives ahead, once for everyone.

Parses the options and calls :func:`humoc.studies.preparation.prepare_reconstruction`; the
libraries land in the code-generation cache (:mod:`humoc.ocp.codegen`), where every later
``humoc reconstruct --codegen`` of a default stride finds them, whatever the subject.
"""

from __future__ import annotations

import os
from pathlib import Path

from humoc.cli.common import EXIT_OK, add_common
from humoc.mocap import Side
from humoc.studies.preparation import prepare_reconstruction
from humoc.workflows.output import Reporter, prepare_output_folder, write_results

NAME = "prepare"


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help="compile the reconstruction's node derivatives once, for every subject",
        description="Compile the C node derivatives that `humoc reconstruct --codegen` uses "
        "for a default stride starting with either foot, on humoc's synthetic walk. They are "
        "cached by the problem's structure, not by the subject's numbers, so any later subject "
        "loads them at once. The cache is --cache, else $HUMOC_CACHE, else "
        "$XDG_CACHE_HOME/humoc/codegen, else ~/.cache/humoc/codegen. Into an empty cache this "
        "takes minutes (one compiler per core); into a full one, seconds.",
    )
    parser.add_argument("--cache", type=Path, metavar="DIR", help="the cache folder to fill")
    parser.add_argument(
        "--side",
        choices=["both", *(str(s) for s in Side)],
        default="both",
        help="the foot whose toe off starts the stride (default both)",
    )
    add_common(parser, needs_out=False)


def run(args, reporter: Reporter) -> int:
    if args.cache is not None:
        os.environ["HUMOC_CACHE"] = str(args.cache)
    sides = tuple(Side) if args.side == "both" else (Side(args.side),)
    reporter.progress("building the template strides (the compiler's progress follows)")
    preparation = prepare_reconstruction(sides=sides)
    reporter.result(
        f"prepared {', '.join(preparation.strides)} strides in {preparation.seconds:.0f} s: "
        f"{preparation.compiled} libraries compiled into {preparation.cache_folder}"
    )
    if args.out is not None:
        out = prepare_output_folder(args.out, args.force)
        path = write_results(out, NAME, preparation.to_dict())
        reporter.progress(f"wrote {path}")
    return EXIT_OK
