"""The per-trial pipeline: a list of named steps, each writing its own folder.

A :class:`Step` has a name (its folder ``DIR/<trial>/<name>/``), a ``run`` that reads the
trial (and the folders of the steps before it) and returns its results (what it wrote to its
``results.json``), a ``measures`` that turns those results into table columns, and the steps
it ``needs`` before it. Each step calls a workflow function of
:data:`humoc.workflows.WORKFLOWS`, the same one its command calls. Adding a step is one entry
in :data:`PIPELINE`: inverse kinematics (``ik``), the stability analysis of its motion
(``analyze``) and the dynamic reconstruction of a stride (``reconstruct``,
:func:`reconstruction_step`).
:func:`select_steps` picks some of them by name (``--steps ik,analysis``).

:func:`run_trial` runs the steps in order and writes ``DIR/<trial>/outcome.json`` last,
atomically: the trial's done marker. The steps an earlier outcome of the trial lists as
finished are kept unless a step they need runs again (a step that runs has its old folder
removed first); ``redo`` runs them all again.
A failing step stops its trial; its error is kept in the outcome (an :class:`InputError`'s
message, or the exception's type and message with the traceback in the trial's
``log.txt``; a :class:`StepResultError`, a solve that did not converge, keeps its measures too).
"""

from __future__ import annotations

import json
import os
import shutil
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from humoc.batch.cohort import TrialSpec
from humoc.errors import InputError
from humoc.ocp import codegen as codegen_cache
from humoc.stability.analysis import COM_CUTOFF_HZ
from humoc.studies.gait_reconstruction import ReconstructionSettings
from humoc.workflows import (
    WORKFLOWS,
    AnalysisSettings,
    IKSettings,
    ReconstructionStepSettings,
    load_motion,
)
from humoc.workflows.output import Reporter, json_ready

OUTCOME_FILE = "outcome.json"
LOG_FILE = "log.txt"
SIDES = ("left", "right")
OK, FAILED = "ok", "failed"
#: ``error_kind`` of a failed trial: bad input, a solve that did not converge, a bug.
INPUT, SOLVER, UNEXPECTED = "input", "solver", "unexpected"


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
    """A named step: ``run(context) -> results``, ``measures(results) -> columns``, and the
    names of the steps whose folders it reads (run first when the step is selected)."""

    name: str
    run: Callable[[TrialContext], dict]
    measures: Callable[[dict], Measures]
    needs: tuple[str, ...] = ()


class StepResultError(Exception):
    """A step that ran to its end with an unusable result (a solve that did not converge):
    the trial fails with this message, and the measures of ``results`` stay in its outcome."""

    def __init__(self, message: str, results: dict):
        super().__init__(message)
        self.results = results


def _ik(context: TrialContext) -> dict:
    spec = context.spec
    settings = IKSettings(
        mass_kg=spec.mass_kg, height_m=spec.height_m, sex=spec.sex, frames=spec.frame_window
    )
    return WORKFLOWS["ik"].run(
        spec.path,
        context.step_folder("ik"),
        settings,
        static=spec.static,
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
    return WORKFLOWS["analyze"].run(
        motion,
        context.step_folder("analysis"),
        AnalysisSettings(mass_kg=context.spec.mass_kg),
        context.reporter,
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


def _reconstruction(
    context: TrialContext,
    settings: ReconstructionSettings | None = None,
    codegen: bool | str = codegen_cache.CACHED,
):
    spec = context.spec
    before = codegen_cache.compilations
    results = WORKFLOWS["reconstruct"].run(
        spec.path,
        context.step_folder("reconstruction"),
        ReconstructionStepSettings(problem=settings or ReconstructionSettings()),
        ik_path=context.step_folder("ik"),
        forces=spec.forces,
        reporter=context.reporter,
        codegen=codegen,
    )
    results["codegen"] = codegen
    results["compiled_libraries"] = codegen_cache.compilations - before
    if not results["converged"]:
        raise StepResultError(
            f"the reconstruction did not converge ({results['solver_status']}, "
            f"{results['iterations']} iterations)",
            results,
        )
    return results


def _reconstruction_measures(results: dict) -> Measures:
    validation = results.get("grf_validation") or {}
    validated = bool(validation.get("available"))
    measures: dict[str, dict] = {
        "trial": {
            "reconstruction_converged": bool(results["converged"]),
            "reconstruction_joint_rms_deg": results["joint_rms_deg"],
            "reconstruction_max_defect": results["max_defect"],
            "reconstruction_iterations": int(results["iterations"]),
            "reconstruction_stride_start_s": (results.get("stride_s") or [None])[0],
            "reconstruction_stride_end_s": (results.get("stride_s") or [None, None])[1],
            "reconstruction_wall_s": results["wall_s"],
            "reconstruction_compiled_libraries": results.get("compiled_libraries"),
            "reconstruction_grf_validated": validated,
        }
    }
    for side in SIDES:
        r = (validation.get("vertical_r") or {}).get(side) if validated else None
        rmse = (validation.get("vertical_rmse_bw") or {}).get(side) if validated else None
        measures[side] = {
            "reconstruction_vertical_r": r,
            "reconstruction_vertical_rmse_bw": rmse,
        }
    return measures


def reconstruction_step(
    settings: ReconstructionSettings | None = None,
    *,
    codegen: bool | str = codegen_cache.CACHED,
) -> Step:
    """The reconstruction step with these settings (default :class:`ReconstructionSettings`,
    as ``humoc reconstruct``): one stride, the one with the most plate events. ``codegen``
    as ``humoc reconstruct``: ``"cached"`` (default) solves with compiled node derivatives
    where ``humoc prepare`` cached every one the stride needs; True compiles what is missing
    (``--codegen``), which every subject of one problem structure shares
    (:mod:`humoc.ocp.codegen`): only the first trial of a cohort compiles; False never
    (``--no-codegen``). Its results and table count the libraries the trial's process
    compiled (``reconstruction_compiled_libraries``)."""
    if settings is None and codegen == codegen_cache.CACHED:
        return Step("reconstruction", _reconstruction, _reconstruction_measures, needs=("ik",))
    run = partial(_reconstruction, settings=settings, codegen=codegen)
    return Step("reconstruction", run, _reconstruction_measures, needs=("ik",))


def with_codegen(steps: Sequence[Step], codegen: bool | str) -> tuple[Step, ...]:
    """``steps`` with the default reconstruction step replaced by one with this ``codegen``
    (:func:`reconstruction_step`; the others as they are)."""
    if codegen == codegen_cache.CACHED:
        return tuple(steps)
    return tuple(
        reconstruction_step(codegen=codegen) if step.run is _reconstruction else step
        for step in steps
    )


#: The per-trial steps, in order.
PIPELINE: tuple[Step, ...] = (
    Step("ik", _ik, _ik_measures),
    Step("analysis", _analysis, _analysis_measures, needs=("ik",)),
    reconstruction_step(),
)


def select_steps(names: str | Sequence[str], pipeline: Sequence[Step] = PIPELINE):
    """The steps of ``pipeline`` named in ``names`` (a comma-separated string or a list), with
    the steps they need, in pipeline order.

    Raises:
        InputError: an unknown or no step name.
    """
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",")]
    names = [n for n in names if n]
    known = {step.name: step for step in pipeline}
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise InputError(
            "--steps",
            f"unknown step {unknown[0]!r}" if unknown else "no step named",
            f"give a comma-separated list of {', '.join(known)}",
        )
    chosen, pending = set(), list(names)
    while pending:
        name = pending.pop()
        if name not in chosen:
            chosen.add(name)
            pending += list(known[name].needs)
    return tuple(step for step in pipeline if step.name in chosen)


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


def finished_steps(outcome: dict | None, folder: Path, spec: TrialSpec) -> list[str]:
    """The steps an earlier outcome of this trial lists as finished whose folders are still
    there, in run order; none when the outcome was of other trial settings (``spec``)."""
    if not outcome or outcome.get("spec") != json.loads(json.dumps(json_ready(spec.to_dict()))):
        return []
    measures = outcome.get("measures") or {}
    return [
        name for name in outcome.get("steps") or {} if name in measures and (folder / name).is_dir()
    ]


def run_trial(
    spec: TrialSpec, out: str | Path, steps: Sequence[Step] = PIPELINE, redo: bool = False
) -> dict:
    """Run the steps on one trial into ``out/<trial id>/``; return its outcome (module doc).

    A step that an earlier outcome of the trial lists as finished is kept (not run) unless
    ``redo`` or a step it needs runs again; so is a finished step not among ``steps`` (a
    step of :data:`PIPELINE`). Never raises for a failing trial: the failure is in the
    outcome (status ``failed``).
    """
    started, cpu_started = time.perf_counter(), time.process_time()
    folder = Path(out) / spec.trial_id
    folder.mkdir(parents=True, exist_ok=True)
    previous = None if redo else read_outcome(folder)
    done = finished_steps(previous, folder, spec)
    rerun: set[str] = set()
    keep = []
    for step in steps:
        if step.name in done and not rerun.intersection(step.needs):
            keep.append(step.name)
        else:
            rerun.add(step.name)
    to_run = [step for step in steps if step.name in rerun]
    needs = {step.name: step.needs for step in (*PIPELINE, *steps)}
    selected = {step.name for step in steps}
    others = [  # finished earlier, not asked for now, and not made stale by a step run now
        name
        for name in done
        if name not in selected and name in needs and not rerun.intersection(needs[name])
    ]
    (folder / OUTCOME_FILE).unlink(missing_ok=True)
    (folder / LOG_FILE).unlink(missing_ok=True)
    kept = set(keep) | set(others)
    for name in sorted(set(needs) | set(done)):
        if name not in kept:  # no stale files of an earlier run, also after a failing step
            shutil.rmtree(folder / name, ignore_errors=True)
    reporter = Reporter(log=folder / LOG_FILE, echo=False)
    context = TrialContext(spec, folder, reporter)
    outcome: dict = {"trial": spec.trial_id, "subject": spec.subject, "status": OK}
    outcome.update({"failed_step": None, "error": None, "error_kind": None})
    outcome.update({"spec": spec.to_dict(), "steps": {}, "measures": {}})
    reporter.progress(f"trial {spec.trial_id}: {spec.path}")
    for name in [*others, *keep]:
        outcome["steps"][name] = {**previous["steps"][name], "reused": True}
        outcome["measures"][name] = previous["measures"][name]
    if keep or others:
        reporter.progress(f"kept the finished steps {', '.join([*keep, *others])}")
    if spec.problem is not None:
        outcome.update(status=FAILED, failed_step="cohort", error=spec.problem, error_kind=INPUT)
        reporter.error(spec.problem)
        to_run = []
    for step in to_run:
        step_started = time.perf_counter()
        try:
            context.step_folder(step.name).mkdir(parents=True)
            results = step.run(context)
            context.results[step.name] = results
            outcome["measures"][step.name] = step.measures(results)
        except StepResultError as failure:
            outcome["measures"][step.name] = step.measures(failure.results)
            outcome.update(
                status=FAILED, failed_step=step.name, error=str(failure), error_kind=SOLVER
            )
            reporter.error(f"{step.name}: {failure}")
            break
        except Exception as error:  # noqa: BLE001 - a failing trial must not stop the others
            bad_input = isinstance(error, InputError)
            outcome.update(
                status=FAILED,
                failed_step=step.name,
                error=str(error) if bad_input else describe_error(error),
                error_kind=INPUT if bad_input else UNEXPECTED,
            )
            reporter.error(f"{step.name}: {outcome['error']}")
            if not bad_input:
                reporter.error(traceback.format_exc())
            break
        outcome["steps"][step.name] = {
            "folder": step.name,
            "wall_s": time.perf_counter() - step_started,
            "reused": False,
        }
    outcome["wall_s"] = time.perf_counter() - started
    outcome["cpu_s"] = time.process_time() - cpu_started
    reporter.progress(f"{outcome['status']} in {outcome['wall_s']:.1f} s")
    _write_atomically(folder / OUTCOME_FILE, outcome)
    return outcome
