"""The cohort table: one row per trial and side, written as Parquet (pyarrow) and CSV.

Columns: ``subject, trial, side, status, failed_step, error, trial_file, static_file, wall_s``,
then the columns of the pipeline's steps (:mod:`humoc.batch.pipeline`) in step order: IK
(``ik_frames``, ``ik_marker_rms_m``, ...), gait (``gait_velocity_m_s``, ``step_length_m``,
``step_width_m``, ``step_duration_s``, ``single_support_s``, ``double_support_s``,
``stance_fraction``, ``swing_fraction``, ``front_foot_outreach_m``, ``rear_foot_outreach_m``,
``n_steps``) and stability (``residual_orbital_energy_{before,after,loss}_{x,y}_m2_s2`` averaged
over the side's heel strikes, Table 5.6; ``margin_of_stability_{min,mean}_m``) and the
reconstruction (``reconstruction_converged``, ``reconstruction_joint_rms_deg``, ...,
``reconstruction_vertical_r`` and ``reconstruction_vertical_rmse_bw`` per side). SI units as
the names say; a measure that was not computed is null (empty in the CSV).
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

BASE_COLUMNS = (
    "subject",
    "trial",
    "side",
    "status",
    "failed_step",
    "error",
    "trial_file",
    "static_file",
    "wall_s",
)
TABLE_STEM = "cohort"


def _columns(rows: Sequence[dict]) -> list[str]:
    columns = list(BASE_COLUMNS)
    for row in rows:
        columns += [key for key in row if key not in columns]
    return columns


def _value(value):
    if isinstance(value, float) and value != value:  # NaN
        return None
    return value


def cohort_table(rows: Sequence[dict]) -> pa.Table:
    """The rows (dicts) as a pyarrow table with every column in every row (null where absent);
    numbers are float64, counts int64, flags bool, the rest strings."""
    columns = _columns(rows)
    arrays = {}
    for name in columns:
        values = [_value(row.get(name)) for row in rows]
        present = [v for v in values if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            kind = pa.bool_()
        elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            kind = pa.int64()
        elif present and all(isinstance(v, int | float) for v in present):
            kind = pa.float64()
            values = [None if v is None else float(v) for v in values]
        else:
            kind = pa.string()
            values = [None if v is None else str(v) for v in values]
        arrays[name] = pa.array(values, type=kind)
    return pa.table(arrays) if columns else pa.table({})


def write_cohort_table(rows: Sequence[dict], folder: Path) -> tuple[Path, Path]:
    """Write ``folder/cohort.parquet`` and ``folder/cohort.csv``; return their paths."""
    rows = sorted(rows, key=lambda r: (r.get("trial") or "", r.get("side") or ""))
    table = cohort_table(rows)
    parquet = folder / f"{TABLE_STEM}.parquet"
    pq.write_table(table, parquet)
    text = folder / f"{TABLE_STEM}.csv"
    columns = table.column_names
    with text.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in table.to_pylist():
            writer.writerow(["" if row[c] is None else _csv(row[c]) for c in columns])
    return parquet, text


def _csv(value) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)
