"""``humoc batch COHORT_DIR --out DIR``: every trial of a cohort through IK, the analysis and
the dynamic reconstruction.

The cohort layout is in :mod:`humoc.batch.cohort` (and ``humoc batch --help``); the per-trial
steps in :mod:`humoc.batch.pipeline` (``--steps`` picks some). ``DIR`` gets ``batch.json``
(the cohort it belongs to, written first), a folder per trial (``<trial>/ik``,
``<trial>/analysis``, ``<trial>/reconstruction``, ``outcome.json`` written last, ``log.txt``),
``cohort.parquet`` and ``cohort.csv`` (one row per trial and side) and ``results.json``
(written at the end, ``status`` "failed" when a trial failed). Running the same command again
skips the trials whose outcome is ok and lists every chosen step, and keeps the finished
steps of the others.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from humoc.batch.cohort import discover_cohort
from humoc.batch.pipeline import PIPELINE, select_steps
from humoc.batch.runner import run_cohort
from humoc.cli.common import EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, add_common
from humoc.cli.output import Reporter, write_results
from humoc.errors import InputError

NAME = "batch"
BATCH_FILE = "batch.json"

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
    add_common(parser, needs_out=True)
    return parser


def _prepare(out: Path, cohort: Path, force: bool) -> None:
    """Accept a new or empty folder, or one of an earlier batch of the same cohort."""
    if out.exists() and not out.is_dir():
        raise InputError("--out", f"{out} is a file, not a folder", "give a folder path")
    marker = out / BATCH_FILE
    if out.is_dir() and any(out.iterdir()) and not force:
        try:
            previous = json.loads(marker.read_text()).get("cohort")
        except (OSError, ValueError, AttributeError):
            previous = None
        if previous is None:
            raise InputError(
                "--out",
                f"{out} already holds files and is no batch folder",
                "choose a new folder, or pass --force to write into it",
            )
        if Path(previous) != cohort:
            raise InputError(
                "--out",
                f"{out} holds the batch of {previous}",
                "choose a new folder, or pass --force to write into it",
            )
    out.mkdir(parents=True, exist_ok=True)
    marker.write_text(json.dumps({"command": NAME, "cohort": str(cohort)}, indent=2) + "\n")


def run(args, reporter: Reporter) -> int:
    if args.workers is not None and args.workers < 1:
        raise InputError("--workers", f"must be at least 1, got {args.workers}")
    steps = select_steps(args.steps)
    cohort = args.cohort.resolve()
    out = args.out.resolve()
    specs = discover_cohort(cohort, exclude=out)  # bad input is refused before DIR is made
    _prepare(out, cohort, args.force)
    names = [step.name for step in steps]
    reporter.progress(f"cohort {cohort}: {len(specs)} trials; steps {', '.join(names)}")
    result = run_cohort(
        specs,
        out,
        steps=steps,
        scheduler=args.scheduler,
        workers=args.workers,
        redo=args.redo,
        progress=reporter.progress,
    )
    failures = [
        {
            "trial": trial,
            "step": result.outcomes[trial]["failed_step"],
            "error": result.outcomes[trial]["error"],
            "kind": result.outcomes[trial]["error_kind"],
        }
        for trial in result.failed
    ]
    parquet, csv_path = result.table_files
    path = write_results(
        out,
        NAME,
        {
            "cohort": str(cohort),
            "status": "failed" if failures else "ok",
            "steps": names,
            "n_trials": len(specs),
            "n_ok": len(result.finished),
            "n_failed": len(failures),
            "ran": list(result.ran),
            "skipped": list(result.skipped),
            "failures": failures,
            "table": parquet.name,
            "table_csv": csv_path.name,
            "scheduler": result.scheduler,
            "workers": result.workers,
            "wall_s": result.wall_s,
        },
    )
    reporter.progress(
        f"{len(result.finished)} ok ({len(result.skipped)} skipped), {len(failures)} failed "
        f"of {len(specs)} trials in {result.wall_s:.1f} s; wrote {parquet}, {csv_path}, {path}"
    )
    if not failures:
        return EXIT_OK
    first = failures[0]
    reporter.error(
        f"{len(failures)} of {len(specs)} trials failed (first: {first['trial']}: "
        f"{first['error']}); see {csv_path}"
    )
    unexpected = any(f["kind"] != "input" for f in failures)
    return EXIT_FAILURE if unexpected else EXIT_BAD_INPUT
