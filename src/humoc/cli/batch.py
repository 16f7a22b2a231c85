"""``humoc batch COHORT_DIR --out DIR``: the batch step (:mod:`humoc.batch.folder`) on the
command line.

The cohort layout is in :mod:`humoc.batch.cohort` (and ``humoc batch --help``); the per-trial
steps in :mod:`humoc.batch.pipeline` (``--steps`` picks some).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humoc.batch import folder
from humoc.batch.pipeline import PIPELINE
from humoc.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILURE,
    EXIT_OK,
    add_common,
    codegen_setting,
)
from humoc.workflows.output import Reporter

NAME = folder.NAME
BATCH_FILE = folder.BATCH_FILE

EPILOG = """cohort folder (names of static trials contain "static" or "calibration"):
  COHORT_DIR/cohort.json        optional: per-trial or per-subject mass_kg, height_m, sex,
                                static, forces, frames ("START:STOP"), subject
  COHORT_DIR/walk01.c3d         a trial; its subject is the file stem
  COHORT_DIR/S01/walk1.c3d      a folder per subject: its trials ...
  COHORT_DIR/S01/walk2.trc      ... a TRC with its forces walk2.mot / walk2_grf.mot ...
  COHORT_DIR/S01/static.c3d     ... and its static trial (scales the model)
  cohort.json: {"defaults": {"sex": "male"}, "subjects": {"S01": {"mass_kg": 60}},
                "trials": {"S01/walk1": {"frames": "0:300"}}}
  cohort.csv:  trial,subject,mass_kg,height_m,sex,static,forces,frames (one row per trial)

steps (--steps, default all): ik (humoc ik), analysis (humoc analyze of the IK),
reconstruction (humoc reconstruct of one stride from the IK; needs about a minute per trial).
output (DIR): <trial>/ik, <trial>/analysis, <trial>/reconstruction, <trial>/outcome.json (the
done marker, written last), cohort.parquet and cohort.csv (one row per trial and side),
results.json. A re-run skips trials whose outcome is ok with every chosen step finished, and
redoes failed or unfinished ones from their first unfinished step.
exit status: 0 every trial ok, 2 some trial failed on bad input, 1 an unexpected failure or
a reconstruction that did not converge.

examples:
  humoc batch cohort/ --out out/cohort
  humoc batch cohort/ --out out/cohort --steps ik,analysis      # no reconstruction
  humoc batch cohort/ --out out/cohort --workers 2 --log out/cohort.log
  humoc batch cohort/ --out out/cohort --scheduler tcp://10.0.0.5:8786
  humoc batch cohort/ --out out/cohort --redo
"""


def add_parser(commands) -> argparse.ArgumentParser:
    parser = commands.add_parser(
        NAME,
        help="IK, stability analysis and reconstruction of every trial of a cohort, on Dask",
        description="Run every trial of COHORT_DIR through scaling and inverse kinematics\n"
        "(humoc ik), the stability and gait analysis (humoc analyze) and the dynamic\n"
        "reconstruction of a stride (humoc reconstruct), in parallel on a local Dask\n"
        "cluster or a running scheduler, and collect gait, stability and reconstruction\n"
        "measures in one table. A failing trial is recorded with its error and does not\n"
        "stop the others. The layout: docs/batch.md.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("cohort", type=Path, metavar="COHORT_DIR", help="the cohort folder")
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running Dask scheduler (e.g. tcp://host:8786); default: a local cluster",
    )
    parser.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="local worker processes, one thread each (default: CPU count)",
    )
    parser.add_argument(
        "--steps",
        default=",".join(step.name for step in PIPELINE),
        metavar="NAMES",
        help="comma-separated steps to run (default %(default)s; a step's needs are added)",
    )
    parser.add_argument(
        "--redo", action="store_true", help="also rerun the trials and steps that finished"
    )
    derivatives = parser.add_mutually_exclusive_group()
    derivatives.add_argument(
        "--codegen",
        action="store_true",
        help="solve the reconstructions with compiled node derivatives, cached for every "
        "subject (the first trial compiles them unless `humoc prepare` did); default: use "
        "them when `humoc prepare` cached all that a stride needs",
    )
    derivatives.add_argument(
        "--no-codegen",
        action="store_true",
        help="CasADi's own derivatives even where compiled ones are cached",
    )
    add_common(parser, needs_out=True)
    return parser


def run(args, reporter: Reporter) -> int:
    settings = folder.BatchSettings(
        steps=args.steps,
        scheduler=args.scheduler,
        workers=args.workers,
        redo=args.redo,
        force=args.force,
        codegen=codegen_setting(args),
    )
    results = folder.batch_folder(args.cohort, args.out, settings, reporter)
    if not results["failures"]:
        return EXIT_OK
    return EXIT_BAD_INPUT if folder.only_bad_input(results) else EXIT_FAILURE
