"""The per-trial pipeline: a list of named steps, each writing its own folder.

A :class:`Step` has a name (its folder ``DIR/<trial>/<name>/``), a ``run`` that reads the
trial (and the folders of the steps before it) and returns its results (what it wrote to its
``results.json``), and a ``measures`` that turns those results into table columns. Adding a
step is one entry in :data:`PIPELINE`.

:func:`run_trial` runs the steps in order in a fresh trial folder and writes
``DIR/<trial>/outcome.json`` last, atomically: the trial's done marker. A folder without it
(an interrupted run) or whose outcome says ``failed`` is redone by the next batch. A failing
step stops its trial; its error is kept in the outcome (an :class:`InputError`'s message, or
the exception's type and message, with the traceback in the trial's ``log.txt``).
"""

from __future__ import annotations

import json
import os
import shutil
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humoc.batch.cohort import TrialSpec
from humoc.cli.analyze import analysis_folder, load_motion
from humoc.cli.ik import ik_folder
from humoc.cli.output import Reporter, json_ready
from humoc.errors import InputError
from humoc.stability.analysis import COM_CUTOFF_HZ

OUTCOME_FILE = "outcome.json"
LOG_FILE = "log.txt"
SIDES = ("left", "right")
OK, FAILED = "ok", "failed"


@dataclass
class TrialContext:
    """What a step sees: the trial, its output folder, the results of the steps before."""

    spec: TrialSpec
    folder: Path
    reporter: Reporter
    results: dict[str, dict] = field(default_factory=dict)

    def step_folder(self, name: str) -> Path:
        return self.folder / name


#: Columns a step contributes: "trial" -> {column: value} for both sides' rows, and
#: "left"/"right" -> {column: value} for that side's row.
Measures = Mapping[str, Mapping[str, float | int | str | bool | None]]


@dataclass(frozen=True)
class Step:
    name: str
    run: Callable[[TrialContext], dict]
    measures: Callable[[dict], Measures]


def _ik(context: TrialContext) -> dict:
    spec = context.spec
    return ik_folder(
        spec.path,
        context.step_folder("ik"),
        static=spec.static,
        mass_kg=spec.mass_kg,
        height_m=spec.height_m,
        sex=spec.sex,
        frames=spec.frame_window,
        reporter=context.reporter,
    )


def _ik_measures(results: dict) -> Measures:
    model = results["model"]
    return {
        "trial": {
            "ik_frames": results["frames"],
            "ik_marker_rms_m": results["marker_rms_m"],
            "ik_marker_mean_residual_m": results["marker_mean_residual_m"],
            "ik_lower_body_only": results["lower_body_only"],
            "ik_scaled_from_static": results["scaling"] is not None,
            "model_mass_kg": model["total_mass_kg"],
            "model_height_m": model["subject"]["height_m"],
        }
    }


def _analysis(context: TrialContext) -> dict:
    motion = load_motion(context.step_folder("ik"), context.spec.forces, COM_CUTOFF_HZ)
    return analysis_folder(
        motion,
        context.step_folder("analysis"),
        mass_kg=context.spec.mass_kg,
        reporter=context.reporter,
    )


def _mean(values: Sequence[float | None]) -> float | None:
    finite = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def _analysis_measures(results: dict) -> Measures:
    gait = results["gait_parameters"] or {}
    stability = results["stability"]
    margin = stability["margin_of_stability_m"] or {}
    measures: dict[str, dict] = {
        "trial": {
            "gait_velocity_m_s": gait.get("gait_velocity_m_s"),
            "margin_of_stability_min_m": margin.get("min"),
            "margin_of_stability_mean_m": margin.get("mean"),
        }
    }
    for side in SIDES:
        row = dict(gait.get(side, {}))
        if row.get("n_steps") is not None:
            row["n_steps"] = int(row["n_steps"])
        strikes = [hs for hs in results["heel_strikes"] if hs["side"] == side]
        row["n_heel_strikes"] = len(strikes)
        # Table 5.6: residual orbital energy before and after the heel strikes of this foot
        for when in ("before", "after", "loss"):
            key = f"energy_{when}_m2_s2"
            for i, axis in enumerate("xy"):
                row[f"residual_orbital_energy_{when}_{axis}_m2_s2"] = _mean(
                    [None if hs[key] is None else hs[key][i] for hs in strikes]
                )
        row["com_velocity_loss_m_s"] = _mean([hs["com_velocity_loss_m_s"] for hs in strikes])
        measures[side] = row
    return measures


#: The per-trial steps, in order.
PIPELINE: tuple[Step, ...] = (
    Step("ik", _ik, _ik_measures),
    Step("analysis", _analysis, _analysis_measures),
)


def describe_error(error: BaseException) -> str:
    """One line: an InputError's message, else the exception's type and message."""
    if isinstance(error, InputError):
        return str(error)
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0] if text else ''}".rstrip(": ")


def trial_rows(spec: TrialSpec, outcome: dict) -> list[dict]:
    """The table rows of one trial (one per side) from its outcome."""
    base = {
        "subject": spec.subject,
        "trial": spec.trial_id,
        "status": outcome["status"],
        "failed_step": outcome.get("failed_step"),
        "error": outcome.get("error"),
        "trial_file": str(spec.path),
        "static_file": None if spec.static is None else str(spec.static),
        "wall_s": outcome.get("wall_s"),
    }
    rows = []
    for side in SIDES:
        row = {**base, "side": side}
        for measures in outcome.get("measures", {}).values():
            row.update(measures.get("trial", {}))
            row.update(measures.get(side, {}))
        rows.append(row)
    return rows


def read_outcome(folder: Path) -> dict | None:
    """The outcome of a trial folder, or None when there is none (or it is unreadable)."""
    try:
        outcome = json.loads((folder / OUTCOME_FILE).read_text())
    except (OSError, ValueError):
        return None
    return outcome if isinstance(outcome, dict) and "status" in outcome else None


def _write_atomically(path: Path, payload: dict) -> None:
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(json_ready(payload), indent=2) + "\n")
    os.replace(partial, path)


def run_trial(spec: TrialSpec, out: str | Path, steps: Sequence[Step] = PIPELINE) -> dict:
    """Run the steps on one trial into ``out/<trial id>/``; return its outcome (module doc).

    Never raises for a failing trial: the failure is in the outcome (status ``failed``).
    """
    started, cpu_started = time.perf_counter(), time.process_time()
    folder = Path(out) / spec.trial_id
    folder.mkdir(parents=True, exist_ok=True)
    (folder / OUTCOME_FILE).unlink(missing_ok=True)
    (folder / LOG_FILE).unlink(missing_ok=True)
    for step in steps:  # no stale files of an earlier run, also after a failing step
        shutil.rmtree(folder / step.name, ignore_errors=True)
    reporter = Reporter(log=folder / LOG_FILE, echo=False)
    context = TrialContext(spec, folder, reporter)
    outcome: dict = {"trial": spec.trial_id, "subject": spec.subject, "status": OK}
    outcome.update({"failed_step": None, "error": None, "error_kind": None})
    outcome.update({"spec": spec.to_dict(), "steps": {}, "measures": {}})
    reporter.progress(f"trial {spec.trial_id}: {spec.path}")
    if spec.problem is not None:
        outcome.update(status=FAILED, failed_step="cohort", error=spec.problem, error_kind="input")
        reporter.error(spec.problem)
        steps = ()
    for step in steps:
        step_started = time.perf_counter()
        try:
            context.step_folder(step.name).mkdir(parents=True)
            results = step.run(context)
            context.results[step.name] = results
            outcome["measures"][step.name] = step.measures(results)
        except Exception as error:  # noqa: BLE001 - a failing trial must not stop the others
            bad_input = isinstance(error, InputError)
            outcome.update(
                status=FAILED,
                failed_step=step.name,
                error=str(error) if bad_input else describe_error(error),
                error_kind="input" if bad_input else "unexpected",
            )
            reporter.error(f"{step.name}: {outcome['error']}")
            if not bad_input:
                reporter.error(traceback.format_exc())
            break
        outcome["steps"][step.name] = {
            "folder": step.name,
            "wall_s": time.perf_counter() - step_started,
        }
    outcome["wall_s"] = time.perf_counter() - started
    outcome["cpu_s"] = time.process_time() - cpu_started
    reporter.progress(f"{outcome['status']} in {outcome['wall_s']:.1f} s")
    _write_atomically(folder / OUTCOME_FILE, outcome)
    return outcome
