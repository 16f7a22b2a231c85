"""Benchmark: a reconstruction started from a template stride against the default start.

The default start of a stride is the trial's IK reference, with velocities, accelerations,
contact forces and torques derived from it (``derive_initial_guess``). Here the contact
forces and torques are instead taken from an already solved stride of the same stage
sequence and first foot, over each stage's normalised time, scaled by the ratio of the body
weights; the positions stay the trial's reference. The template is a recorded walk's solved
stride (RCH.08) or humoc's synthetic walk's. Each case solves the trial both ways in one
process (CasADi's derivatives, no code generation) and reports iterations, objectives and
joint RMS: a template start is only worth having if it reaches the default start's optimum.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/template_start.py [case ...]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from lab_corpus import DATA, RECORDINGS, run_asking

from harness import report, run_cases

IK_ROOT = Path(tempfile.gettempdir()) / "humoc_benchmark_template_ik"
WALKS = {
    "pig": "btk_PiG_Motion-FlatFoot-Full",
    "rch": "c3dparser_RCH.08",
    "fw": "btk_FunctionalWalk",
    "ist": "c3dorg_ist_gait",
}
COLUMNS = [
    "case",
    "status",
    "iterations",
    "iterations_default",
    "objective",
    "objective_default",
    "objective_relative_difference",
    "joint_rms_deg",
    "joint_rms_default_deg",
    "solve_s",
    "solve_default_s",
    "wall_s",
    "peak_rss_mb",
]


def _recording(key: str):
    return next(r for r in RECORDINGS if Path(r.path).stem == WALKS[key])


def prepare_ik() -> None:
    """``humoc ik --range gait`` of each walk (as the lab corpus runs it), once."""
    for key in WALKS:
        folder = IK_ROOT / WALKS[key]
        if (folder / "ik.mot").is_file():
            continue
        recording = _recording(key)
        arguments = ["ik", str(DATA / recording.path), "--range", "gait"]
        if recording.static:
            arguments += ["--static", str(DATA / recording.static)]
        if recording.forces:
            arguments += ["--forces", str(DATA / recording.forces)]
        code, output, _, _ = run_asking(recording, [*arguments, "--out", str(folder), "--force"])
        if code != 0:
            raise RuntimeError(f"humoc ik of {recording.path} failed: {output[-300:]}")


def _study(key: str):
    from humoc.mocap import load_ik_result, load_trial
    from humoc.studies.gait_reconstruction import GaitReconstruction, ReconstructionSettings

    recording = _recording(key)
    forces = DATA / recording.forces if recording.forces else None
    trial = load_trial(DATA / recording.path, None, forces)
    ik = load_ik_result(IK_ROOT / WALKS[key])
    return GaitReconstruction.from_trial(trial, ik, ReconstructionSettings())


def _synthetic_study(side):
    from humoc.mocap import EventKind
    from humoc.mocap.synthetic import synthetic_walk
    from humoc.studies.gait_reconstruction import GaitReconstruction, ReconstructionSettings

    walk = synthetic_walk()
    toe_offs = sorted(
        e.time_s for e in walk.events if e.kind is EventKind.TOE_OFF and e.side is side
    )
    return GaitReconstruction(
        walk.model,
        walk.time_s,
        walk.q,
        walk.events,
        ReconstructionSettings(),
        start_s=toe_offs[0],
        plates=walk.plates,
        source="synthetic template",
    )


def _compare(trial: str, template: str) -> dict:
    from humoc.ocp.guess import Guess

    default = _study(trial)
    side = default.events["toe_off_A"].side
    source = _synthetic_study(side) if template == "synthetic" else _study(template)
    if [s.name for s in source.stages] != [s.name for s in default.stages] or (
        source.events["toe_off_A"].side != side
    ):
        return {"status": "template of another structure or first foot", "iterations": -1}
    solved = source.solve().solution
    started = time.perf_counter()
    cold = default.solve()
    cold_s = time.perf_counter() - started
    warm = _study(trial)
    ratio = warm.body_weight_n / source.body_weight_n
    for phase in solved.phases:
        for variable in ("contact_forces", "tau"):
            values = ratio * np.asarray(getattr(phase, variable))
            if values.size:
                columns = np.linspace(0.0, 1.0, values.shape[1])
                warm.problem.set_initial_guess(phase.name, variable, Guess(columns, values))
    started = time.perf_counter()
    hot = warm.solve()
    hot_s = time.perf_counter() - started
    objective, reference = hot.solution.objective, cold.solution.objective
    return {
        "status": hot.solution.status,
        "iterations": hot.solution.iterations,
        "iterations_default": cold.solution.iterations,
        "objective": objective,
        "objective_default": reference,
        "objective_relative_difference": abs(objective - reference) / abs(reference),
        "joint_rms_deg": hot.joint_rms_deg(),
        "joint_rms_default_deg": cold.joint_rms_deg(),
        "solve_s": hot_s,
        "solve_default_s": cold_s,
    }


def pig_from_rch():
    return _compare("pig", "rch")


def pig_from_synthetic():
    return _compare("pig", "synthetic")


def rch_from_synthetic():
    return _compare("rch", "synthetic")


def fw_from_synthetic():
    return _compare("fw", "synthetic")


def ist_from_synthetic():
    return _compare("ist", "synthetic")


CASES = [
    "pig_from_rch",
    "pig_from_synthetic",
    "rch_from_synthetic",
    "fw_from_synthetic",
    "ist_from_synthetic",
]

if __name__ == "__main__":
    prepare_ik()
    chosen = sys.argv[1:] or CASES
    rows = run_cases("template_start", chosen, timeout_s=900)
    report("template_start", rows, COLUMNS)
