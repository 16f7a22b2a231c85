"""Cohort batches: every trial of a cohort folder through IK and the stability analysis, on
Dask, into one folder per trial and one table of gait and stability measures (docs/batch.md).
"""

from humoc.batch.cohort import TrialSpec, discover_cohort
from humoc.batch.pipeline import PIPELINE, Step, TrialContext, run_trial
from humoc.batch.runner import BatchResult, run_cohort
from humoc.batch.table import cohort_table, write_cohort_table

__all__ = [
    "PIPELINE",
    "BatchResult",
    "Step",
    "TrialContext",
    "TrialSpec",
    "cohort_table",
    "discover_cohort",
    "run_cohort",
    "run_trial",
    "write_cohort_table",
]
