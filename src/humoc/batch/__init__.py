"""Cohort batches: every trial of a cohort folder through IK, the stability analysis and the
dynamic reconstruction, on Dask, into one folder per trial and one table of gait, stability
and reconstruction measures (docs/batch.md).
"""

from humoc.batch.cohort import TrialSpec, discover_cohort
from humoc.batch.folder import BatchSettings, batch_folder
from humoc.batch.pipeline import (
    PIPELINE,
    Step,
    StepResultError,
    TrialContext,
    reconstruction_step,
    run_trial,
    select_steps,
)
from humoc.batch.runner import BatchResult, run_cohort
from humoc.batch.table import cohort_table, write_cohort_table

__all__ = [
    "PIPELINE",
    "BatchResult",
    "BatchSettings",
    "Step",
    "StepResultError",
    "TrialContext",
    "TrialSpec",
    "batch_folder",
    "cohort_table",
    "discover_cohort",
    "reconstruction_step",
    "run_cohort",
    "run_trial",
    "select_steps",
    "write_cohort_table",
]
