"""The batch step: every trial of a cohort folder through the per-trial pipeline into one
output folder.

``out`` gets ``batch.json`` (the cohort it belongs to, written first), a folder per trial
(``<trial>/ik``, ``<trial>/analysis``, ``<trial>/reconstruction``, ``outcome.json`` written
last, ``log.txt``), ``cohort.parquet`` and ``cohort.csv`` (one row per trial and side) and
``results.json`` (written at the end, ``status`` "failed" when a trial failed). Running the
same batch again skips the trials whose outcome is ok and lists every chosen step, and keeps
the finished steps of the others.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from humoc.batch.cohort import discover_cohort
from humoc.batch.pipeline import INPUT, PIPELINE, select_steps, with_codegen
from humoc.batch.runner import run_cohort
from humoc.errors import InputError
from humoc.ocp.codegen import CACHED
from humoc.workflows.output import Reporter, write_results

NAME = "batch"
BATCH_FILE = "batch.json"


@dataclass(frozen=True)
class BatchSettings:
    """How the cohort runs.

    Attributes:
        steps: the step names (a comma-separated string or a list; a step's needs are added).
        scheduler: a running Dask scheduler's address (None: a local cluster).
        workers: local worker processes, one thread each (None: the CPU count).
        redo: also rerun the trials and steps that finished.
        force: write into an ``out`` that holds files of something other than this cohort's
            batch.
        codegen: how the reconstructions get their node derivatives
            (:func:`humoc.batch.pipeline.reconstruction_step`): ``"cached"`` (default) the
            compiled ones where ``humoc prepare`` cached them all; True compiles them (cached
            by problem structure: the first trial compiles, the others load them); False
            CasADi's own.

    Raises:
        InputError: fewer than one worker, an unknown step.
    """

    steps: str | Sequence[str] = tuple(step.name for step in PIPELINE)
    scheduler: str | None = None
    workers: int | None = None
    redo: bool = False
    force: bool = False
    codegen: bool | str = CACHED

    def __post_init__(self):
        if self.workers is not None and self.workers < 1:
            raise InputError("--workers", f"must be at least 1, got {self.workers}")
        select_steps(self.steps)


def prepare_batch_folder(out: Path, cohort: Path, force: bool) -> None:
    """Accept a new or empty folder, or one of an earlier batch of the same cohort, and write
    its ``batch.json``.

    Raises:
        InputError: ``out`` is a file, or holds other files and ``force`` is not set.
    """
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


def batch_folder(
    cohort: Path,
    out: Path,
    settings: BatchSettings | None = None,
    reporter: Reporter | None = None,
) -> dict:
    """Run the cohort folder ``cohort`` into ``out`` (module doc); return the results of
    ``out/results.json``: ``status`` ("ok" or "failed"), counts, ``failures`` (per failed
    trial its ``step``, ``error`` and ``kind``: "input", "solver" or "unexpected") and
    ``wall_s`` [s]. The cohort is read before ``out`` is made, so that bad input leaves none.

    Raises:
        InputError: a cohort that cannot be read, an ``out`` that cannot be used.
    """
    settings = settings or BatchSettings()
    reporter = reporter or Reporter(echo=False)
    steps = with_codegen(select_steps(settings.steps), settings.codegen)
    cohort, out = cohort.resolve(), out.resolve()
    specs = discover_cohort(cohort, exclude=out)
    prepare_batch_folder(out, cohort, settings.force)
    names = [step.name for step in steps]
    reporter.progress(f"cohort {cohort}: {len(specs)} trials; steps {', '.join(names)}")
    result = run_cohort(
        specs,
        out,
        steps=steps,
        scheduler=settings.scheduler,
        workers=settings.workers,
        redo=settings.redo,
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
    results = {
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
    }
    path = write_results(out, NAME, results)
    reporter.progress(
        f"{len(result.finished)} ok ({len(result.skipped)} skipped), {len(failures)} failed "
        f"of {len(specs)} trials in {result.wall_s:.1f} s; wrote {parquet}, {csv_path}, {path}"
    )
    if failures:
        first = failures[0]
        reporter.error(
            f"{len(failures)} of {len(specs)} trials failed (first: {first['trial']}: "
            f"{first['error']}); see {csv_path}"
        )
    return results


def only_bad_input(results: dict) -> bool:
    """Whether every failure of a batch's results was bad input (none unexpected or unsolved)."""
    return all(f["kind"] == INPUT for f in results["failures"])
