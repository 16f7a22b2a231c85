"""``humoc report``: the report step (:mod:`humoc.report.step`) on the command line.

Each DIR is a folder holding a ``results.json`` (written by humoc ik, analyze, sts, ...) or a
folder whose direct subfolders hold them (such as ``humoc demo``'s output). The page has a
section per folder, chosen by its ``command``, and a note for each part none of them holds;
it opens without network access (inline styles, script, figures and data).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humoc.cli.common import EXIT_OK, log_file
from humoc.report import step as report
from humoc.workflows.output import Reporter

NAME = report.NAME


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help="a self-contained HTML report of result folders",
        description="Build one HTML page (tables, figures and a 3D stick-figure animation) "
        "from the results of humoc ik, analyze and sts. It opens offline.",
        epilog="examples:\n  humoc report out\n  humoc report out/ik out/analyze --out walk.html",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("folders", type=Path, nargs="+", metavar="DIR", help="result folders")
    parser.add_argument(
        "--out", type=Path, metavar="FILE", help="the page (default: DIR/report.html)"
    )
    parser.add_argument(
        "--force", action="store_true", help="replace FILE even if humoc did not write it"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    parser.add_argument(
        "--log", type=log_file, metavar="FILE", help="also append progress and errors to FILE"
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on failure")


def run(args, reporter: Reporter) -> int:
    settings = report.ReportSettings(force=args.force)
    report.report_file(args.folders, args.out, settings, reporter)
    return EXIT_OK
