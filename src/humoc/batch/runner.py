"""Running a cohort's trials on Dask: a local cluster, or any running scheduler.

:func:`run_cohort` finds the trials (:func:`humoc.batch.cohort.discover_cohort`), skips those
whose folder holds an ``ok`` outcome that lists every chosen step as finished (unless
``redo``), runs the others (keeping their finished leading steps) with
:func:`humoc.batch.pipeline.run_trial` as Dask tasks, reports progress as each one ends, and
writes the cohort table (:mod:`humoc.batch.table`). The local cluster has one process per
worker and one thread each (the pipeline is single-threaded numpy and CasADi; Dask sets
``OPENBLAS_NUM_THREADS=1`` and friends in its worker processes). With a scheduler address the
workers must import the same humoc and see the cohort and output folders at the same paths.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from humoc.batch.cohort import TrialSpec, discover_cohort
from humoc.batch.pipeline import (
    FAILED,
    OK,
    OUTCOME_FILE,
    PIPELINE,
    Step,
    describe_error,
    finished_steps,
    read_outcome,
    run_trial,
    trial_rows,
)
from humoc.batch.table import write_cohort_table


@dataclass
class BatchProgress:
    """Counts of a batch as it runs; ``line()`` is the progress message."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    started: float = field(default_factory=time.perf_counter)

    @property
    def elapsed_s(self) -> float:
        return time.perf_counter() - self.started

    def line(self) -> str:
        finished = self.skipped + self.done + self.failed
        return (
            f"[{finished}/{self.total}] done {self.done}, failed {self.failed}, "
            f"skipped {self.skipped}; elapsed {self.elapsed_s:.1f} s"
        )


@dataclass(frozen=True)
class BatchResult:
    """What a batch did: outcomes by trial id, which were skipped, the table files."""

    outcomes: dict[str, dict]
    skipped: tuple[str, ...]
    ran: tuple[str, ...]
    table_files: tuple[Path, ...]
    wall_s: float
    workers: int
    scheduler: str

    @property
    def failed(self) -> tuple[str, ...]:
        return tuple(t for t, o in sorted(self.outcomes.items()) if o["status"] == FAILED)

    @property
    def finished(self) -> tuple[str, ...]:
        return tuple(t for t, o in sorted(self.outcomes.items()) if o["status"] == OK)


def _client(scheduler: str | None, workers: int):
    """A Dask client of ``scheduler``, else of a new local cluster (returned as well). Dask is
    imported here, not with the module: every ``humoc`` command imports this package, and
    Dask's import costs about 0.5 s."""
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="20s"), None
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    return Client(cluster), cluster


def _reconstruction_summary(outcome: dict) -> str:
    """``; reconstruction S s, N iterations[, K libraries compiled]`` of a trial's outcome, or
    "" without a reconstruction step."""
    trial = (outcome.get("measures", {}).get("reconstruction") or {}).get("trial") or {}
    if trial.get("reconstruction_wall_s") is None:
        return ""
    text = (
        f"; reconstruction {trial['reconstruction_wall_s']:.1f} s, "
        f"{trial.get('reconstruction_iterations')} iterations"
    )
    compiled = trial.get("reconstruction_compiled_libraries")
    return text + (f", {compiled} libraries compiled" if compiled else "")


def _lost(spec: TrialSpec, error: BaseException) -> dict:
    """The outcome of a task that ended without one (its worker died, the scheduler left)."""
    return {
        "trial": spec.trial_id,
        "subject": spec.subject,
        "status": FAILED,
        "failed_step": None,
        "error": describe_error(error),
        "error_kind": "unexpected",
        "spec": spec.to_dict(),
        "steps": {},
        "measures": {},
    }


def run_cohort(
    cohort: str | Path | Sequence[TrialSpec],
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    steps: Sequence[Step] = PIPELINE,
    redo: bool = False,
    progress: Callable[[str], None] = lambda message: None,
) -> BatchResult:
    """Run every trial of a cohort through the pipeline on Dask (module doc).

    Args:
        cohort: a cohort folder, or the trials already discovered.
        out: the output folder (created); one folder per trial, the table beside them.
        scheduler: address of a running Dask scheduler; None starts a local cluster.
        workers: local worker processes (default: the CPU count, at most one per trial).
        steps: the per-trial pipeline (:func:`humoc.batch.pipeline.select_steps` picks some).
        redo: run every trial and step again, also those an earlier outcome lists as done.
        progress: called with a one-line message as each trial ends.
    Raises:
        InputError: the cohort folder is missing, has no trials or a malformed cohort file.
    """
    started = time.perf_counter()
    out = Path(out).resolve()
    found = isinstance(cohort, str | Path)
    specs = discover_cohort(cohort, exclude=out) if found else list(cohort)
    out.mkdir(parents=True, exist_ok=True)
    names = {step.name for step in steps}
    outcomes: dict[str, dict] = {}
    to_run: list[TrialSpec] = []
    for spec in specs:
        previous = None if redo else read_outcome(out / spec.trial_id)
        finished = set(finished_steps(previous, out / spec.trial_id, spec))
        if previous is not None and previous["status"] == OK and names <= finished:
            outcomes[spec.trial_id] = previous
        else:
            to_run.append(spec)
    skipped = tuple(spec.trial_id for spec in specs if spec.trial_id in outcomes)
    counts = BatchProgress(total=len(specs), skipped=len(skipped), started=started)
    if skipped:
        progress(f"skipped {len(skipped)} finished trials (their {OUTCOME_FILE} says ok)")
    n_workers = max(1, min(workers or os.cpu_count() or 1, len(to_run) or 1))
    where = scheduler or f"a local cluster of {n_workers} worker process(es)"
    if to_run:
        progress(f"running {len(to_run)} trials on {where} ...")
        client, cluster = _client(scheduler, n_workers)
        try:
            futures = {
                client.submit(run_trial, spec, out, tuple(steps), redo, pure=False): spec
                for spec in to_run
            }
            from distributed import as_completed

            for future in as_completed(futures):
                spec = futures[future]
                try:
                    outcome = future.result()
                except Exception as error:  # noqa: BLE001 - a lost worker fails one trial
                    outcome = _lost(spec, error)
                outcomes[spec.trial_id] = outcome
                if outcome["status"] == OK:
                    counts.done += 1
                    message = f"ok {spec.trial_id} ({outcome.get('wall_s', 0):.1f} s"
                    message += f"{_reconstruction_summary(outcome)})"
                else:
                    counts.failed += 1
                    message = f"FAILED {spec.trial_id}: {outcome['error']}"
                progress(f"{counts.line()}: {message}")
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    rows = [row for spec in specs for row in trial_rows(spec, outcomes[spec.trial_id])]
    table_files = write_cohort_table(rows, out)
    return BatchResult(
        outcomes=outcomes,
        skipped=skipped,
        ran=tuple(spec.trial_id for spec in to_run),
        table_files=table_files,
        wall_s=time.perf_counter() - started,
        workers=0 if scheduler else n_workers,
        scheduler=where,
    )
