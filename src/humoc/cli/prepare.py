"""``humoc prepare``: the preparation step (:mod:`humoc.workflows.preparation`) on the
command line: compile the reconstruction's node derivatives ahead, once for every subject.

The libraries land in the code-generation cache (:mod:`humoc.ocp.codegen`), where every later
``humoc reconstruct --codegen`` of a default stride finds them, whatever the subject.
"""

from __future__ import annotations

import os

from humoc.cli.common import EXIT_OK, add_common
from humoc.mocap import Side
from humoc.studies.preparation import PREPARED_BODIES
from humoc.workflows import WORKFLOWS
from humoc.workflows.output import Reporter, prepare_output_folder
from humoc.workflows.preparation import NAME, PreparationSettings


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help=WORKFLOWS[NAME].summary,
        description="Compile the C node derivatives that `humoc reconstruct --codegen` uses "
        "for a default stride starting with either foot, on humoc's synthetic walk, for each "
        "body the marker sets give: full (34 DoFs), trunk (head and arms rigid, 23) and lower "
        "(trunk, head and arms rigid, 20). They are "
        "cached by the problem's structure, not by the subject's numbers, so any later subject "
        "loads them at once. The cache is --cache, else $HUMOC_CACHE, else "
        "$XDG_CACHE_HOME/humoc/codegen, else ~/.cache/humoc/codegen. Into an empty cache this "
        "takes minutes (one compiler per core); into a full one, seconds.",
    )
    parser.add_argument("--cache", metavar="DIR", help="the cache folder to fill")
    parser.add_argument(
        "--side",
        choices=["both", *(str(s) for s in Side)],
        default="both",
        help="the foot whose toe off starts the stride (default both)",
    )
    parser.add_argument(
        "--body",
        choices=["all", *PREPARED_BODIES],
        default="all",
        help="the DoF set to prepare (default all): full 34, trunk 23 (head and arms rigid), "
        "lower 20 (trunk too)",
    )
    add_common(parser, needs_out=False)


def run(args, reporter: Reporter) -> int:
    if args.cache is not None:
        os.environ["HUMOC_CACHE"] = str(args.cache)
    sides = tuple(Side) if args.side == "both" else (args.side,)
    out = prepare_output_folder(args.out, args.force) if args.out is not None else None
    bodies = tuple(PREPARED_BODIES) if args.body == "all" else (args.body,)
    settings = PreparationSettings(sides=sides, bodies=bodies)
    results = WORKFLOWS[NAME].run(out, settings, reporter)
    reporter.result(
        f"prepared {', '.join(results['strides'])} strides in {results['seconds']:.0f} s: "
        f"{results['compiled']} libraries compiled into {results['cache_folder']}"
    )
    return EXIT_OK
