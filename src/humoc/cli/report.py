"""``humoc report``: one self-contained HTML page of humoc result folders.

Each DIR is a folder holding a ``results.json`` (written by humoc ik, analyze, sts, ...) or a
folder whose direct subfolders hold them (such as ``humoc demo``'s output). The page has a
section per folder, chosen by its ``command``, and a note for each part none of them holds;
it opens without network access (inline styles, script, figures and data).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humoc.cli.common import EXIT_OK
from humoc.cli.output import Reporter, log_file
from humoc.errors import InputError
from humoc.report import write_report
from humoc.report.html import GENERATOR

NAME = "report"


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


def _check_target(path: Path, force: bool) -> None:
    if path.is_dir():
        raise InputError("--out", f"{path} is a folder", "give a file name such as report.html")
    if path.exists() and not force and GENERATOR not in path.read_text(errors="replace")[:2000]:
        raise InputError(
            "--out", f"{path} exists and is not a humoc report", "choose another file or --force"
        )


def run(args, reporter: Reporter) -> int:
    target = args.out if args.out is not None else args.folders[0] / "report.html"
    _check_target(target, args.force)
    reporter.progress(f"building the report of {', '.join(map(str, args.folders))} ...")
    path = write_report(args.folders, target)
    reporter.result(f"report: {path}")
    return EXIT_OK
